"""Design files: expansion, ids, validation errors that cite file, key and allowed values.

No rendering here: these tests only read design files.
"""

from __future__ import annotations

import tomllib

import pytest

from conftest import lipstim
from stimuli.batch import design as design_mod
from stimuli.batch.design import load_design
from visemes.errors import LipstimError


def write(tmp_path, text, name="exp.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def error_of(tmp_path, text) -> str:
    path = write(tmp_path, text)
    with pytest.raises(LipstimError) as exc:
        load_design(path)
    message = str(exc.value)
    assert "\n" not in message
    assert str(path) in message
    return message


def test_factorial_expansion_in_written_order_with_exclusions(tmp_path):
    d = load_design(
        write(
            tmp_path,
            """
[factors]
vowel = ["a", "i"]
consonant = ["b", "d", "g"]
rate = [1.0, 1.5]
[[exclude]]
vowel = "i"
consonant = ["d", "g"]
rate = 1.5
""",
        )
    )
    assert d.excluded == 2 and len(d.stimuli) == 2 * 3 * 2 - 2
    ids = [s.id for s in d.stimuli]
    # the first factor varies slowest; rate varies, so it is part of the default id
    assert ids[:4] == ["aba_rate1", "aba_rate1.5", "ada_rate1", "ada_rate1.5"]
    assert "idi_rate1.5" not in ids and "igi_rate1.5" not in ids and "ibi_rate1.5" in ids
    s = d.stimuli[1]
    assert s.text == "a/b/a" and s.settings.rate == 1.5
    assert s.levels == {"vowel": "a", "consonant": "b", "rate": 1.5}
    assert len(set(ids)) == len(ids)


def test_same_design_gives_the_same_ids_and_settings(tmp_path):
    text = (
        '[factors]\nconsonant = ["p", "th"]\nview = ["front", "mouth"]\nfps = [25, "30000/1001"]\n'
    )
    a = load_design(write(tmp_path, text, "a.toml"))
    b = load_design(write(tmp_path, text, "b.toml"))
    assert [(s.id, s.settings) for s in a.stimuli] == [(s.id, s.settings) for s in b.stimuli]
    assert a.stimuli[1].id == "apa_front_30000-1001fps"
    assert a.stimuli[1].settings.fps == "30000/1001" and a.stimuli[0].settings.fps == "25/1"


def test_naming_patterns_folders_and_fixed_settings(tmp_path):
    d = load_design(
        write(
            tmp_path,
            """
[factors]
consonant = ["b", "m"]
size = [[64, 48], "160x120"]
[settings]
vowel = "u"
view = "profile"
crf = 23
[naming]
id = "{index}-{vcv}-{size}"
folder = "{view}/{size}"
[outputs]
frames = true
""",
        )
    )
    assert [s.stem for s in d.stimuli] == [
        "profile/64x48/1-ubu-64x48",
        "profile/160x120/2-ubu-160x120",
        "profile/64x48/3-umu-64x48",
        "profile/160x120/4-umu-160x120",
    ]
    s = d.stimuli[3]
    assert s.settings.size == (160, 120) and s.settings.view == "profile"
    assert s.settings.crf == 23 and s.settings.frames == "png8" and s.text == "u/m/u"


def test_every_shipped_view_and_text_factor(tmp_path):
    d = load_design(
        write(
            tmp_path,
            '[factors]\ntext = ["a/b/a/d/a", "AA1 M AA1"]\n'
            'view = ["front", "three-quarter", "profile", "mouth"]\n',
        )
    )
    assert [s.id for s in d.stimuli][:2] == ["abada_front", "abada_three-quarter"]
    assert d.stimuli[-1].id == "AA1-M-AA1_mouth" and d.stimuli[-1].text == "AA1 M AA1"


def test_rendering_presets_are_factors_and_settings(tmp_path):
    d = load_design(
        write(
            tmp_path,
            '[factors]\nconsonant = ["b"]\nlighting = ["studio", "flat"]\n'
            'background = ["grey18", "black"]\n[settings]\nantialias = "msaa4"\n'
            'detail = "full"\n',
        )
    )
    assert [s.id for s in d.stimuli] == [
        "aba_studio_bg-grey18", "aba_studio_bg-black", "aba_flat_bg-grey18", "aba_flat_bg-black",
    ]  # fmt: skip
    got = [(s.settings.lighting, s.settings.background) for s in d.stimuli]
    assert got == [("studio", "grey18"), ("studio", "black"), ("flat", "grey18"), ("flat", "black")]
    assert {(s.settings.antialias, s.settings.detail) for s in d.stimuli} == {("msaa4", "full")}


@pytest.mark.parametrize(
    "text, key, words",
    [
        ('[factorz]\nconsonant = ["b"]', "factorz", ["allowed: experiment, factors"]),
        (
            '[factors]\nconsonant = ["b"]\ncolour = ["x"]',
            "factors.colour",
            ["allowed:", "view", "lighting", "background", "antialias", "detail"],
        ),
        (
            '[factors]\nconsonant = ["b"]\nlighting = ["x"]',
            "factors.lighting[0]",
            ["lighting preset", "allowed: studio, flat"],
        ),
        (
            '[factors]\nconsonant = ["b"]\nbackground = ["grey18", "blue"]',
            "factors.background[1]",
            ["allowed: grey18, black, white, green"],
        ),
        (
            '[factors]\nconsonant = ["b"]\n[settings]\nantialias = "fxaa"',
            "settings.antialias",
            ["allowed: ssaa2, msaa4, none"],
        ),
        (
            '[factors]\nconsonant = ["b"]\n[settings]\ndetail = "low"',
            "settings.detail",
            ["allowed: full, reduced"],
        ),
        ('[factors]\nconsonant = ["b", "q"]', "factors.consonant[1]", ["'q'", "allowed:", "th"]),
        (
            '[factors]\nconsonant = ["b"]\nvowel = ["y"]',
            "factors.vowel[0]",
            ["allowed: a, e, i, o, u"],
        ),
        ('[factors]\nconsonant = ["b"]\nview = ["side"]', "factors.view[0]", ["front", "profile"]),
        ('[factors]\nconsonant = ["b"]\nrate = [9]', "factors.rate[0]", ["0.25..4"]),
        ('[factors]\nconsonant = ["b"]\nsize = [[65, 48]]', "factors.size[0]", ["even"]),
        ('[factors]\nconsonant = ["b"]\nfps = ["fast"]', "factors.fps[0]", ["30000/1001"]),
        ('[factors]\nconsonant = "b"', "factors.consonant", ["non-empty list"]),
        ('[factors]\nconsonant = ["b", "b"]', "factors.consonant[1]", ["twice"]),
        ('[factors]\nview = ["front"]', "factors", ["consonant", "text"]),
        (
            '[factors]\nconsonant = ["b"]\n[settings]\npreset = "quick"',
            "settings.preset",
            ["medium"],
        ),
        ('[factors]\nconsonant = ["b"]\n[settings]\ncrf = 60', "settings.crf", ["0..51"]),
        ('[factors]\nconsonant = ["b"]\n[settings]\nface = "nobody"', "settings.face", ["default"]),
        (
            '[factors]\nconsonant = ["b"]\n[settings]\nface = "f/none.toml"',
            "settings.face",
            ["does not exist"],
        ),
        (
            '[factors]\nconsonant = ["b"]\nview=["front"]\n[settings]\nview = "front"',
            "settings.view",
            ["one place"],
        ),
        (
            '[factors]\nconsonant = ["b"]\n[[exclude]]\nview = "front"',
            "exclude[0].view",
            ["not a factor"],
        ),
        (
            '[factors]\nconsonant = ["b", "d"]\n[[exclude]]\nconsonant = "g"',
            "exclude[0].consonant",
            ["not a level"],
        ),
        (
            '[factors]\nconsonant = ["b"]\n[[exclude]]\nconsonant = "b"',
            "exclude",
            ["every stimulus"],
        ),
        (
            '[factors]\nconsonant = ["b"]\n[naming]\nid = "{vcv}_{colour}"',
            "naming.id",
            ["{colour}", "{view}"],
        ),
        ('[factors]\nconsonant = ["b"]\n[naming]\nname = "x"', "naming.name", ["id, folder"]),
        (
            '[factors]\nconsonant = ["b"]\nview = ["front", "mouth"]\n[naming]\nid = "{vcv}"',
            "naming.id",
            ["same id 'aba'", "{view}"],
        ),
        ('[factors]\nconsonant = ["b"]\n[outputs]\nvideo = "avi"', "outputs.video", ["mp4"]),
        (
            '[factors]\nconsonant = ["b"]\n[outputs]\nposter = true',
            "outputs.poster",
            ["frames", "trial_lists"],
        ),
        (
            '[factors]\nconsonant = ["b"]\n[outputs]\ndegradations = ["blur"]',
            "outputs.degradations",
            ["[factors]"],
        ),
    ],
)
def test_errors_cite_file_key_and_allowed_values(tmp_path, text, key, words):
    message = error_of(tmp_path, text)
    assert f"key '{key}'" in message, message
    for w in words:
        assert w in message, message


@pytest.mark.parametrize(
    "pattern",
    ["../up", "/etc", "a/../../b", ".hidden", "{vcv}/..", "x y"],
)
def test_no_name_from_a_design_escapes_the_output_folder(tmp_path, pattern):
    for key in ("id", "folder"):
        message = error_of(
            tmp_path, f'[factors]\nconsonant = ["b"]\n[naming]\n{key} = "{pattern}"\n'
        )
        assert f"naming.{key}" in message


def test_reserved_ids_are_refused(tmp_path):
    message = error_of(tmp_path, '[factors]\nconsonant = ["b"]\n[naming]\nid = "batch-report"')
    assert "naming.id" in message


def test_a_key_whose_settings_field_this_version_lacks_is_refused(tmp_path, monkeypatch):
    fields = design_mod.settings_fields() - {"audio_offset_ms"}
    monkeypatch.setattr(design_mod, "settings_fields", lambda: fields)
    message = error_of(tmp_path, '[factors]\nconsonant = ["b"]\naudio_offset_ms = [0]')
    assert "factor audio_offset_ms is not supported by this version" in message
    assert "factors.audio_offset_ms" in message


def wav(path, channels=1, rate=48000, n=4800):
    import wave

    with wave.open(str(path), "wb") as w:
        w.setnchannels(channels)
        w.setsampwidth(2)
        w.setframerate(rate)
        w.writeframes(b"\0\0" * channels * n)
    return path


def test_degradation_levels_audio_and_outputs_reach_each_stimulus(tmp_path):
    (tmp_path / "wav").mkdir()
    for token in ("aba", "ada"):
        wav(tmp_path / "wav" / f"{token}.wav")
    d = load_design(
        write(
            tmp_path,
            """
[factors]
consonant = ["b", "d"]
degradation = ["none", "blur3", "blur:sigma=6.0"]
audio_offset_ms = [-200, 150.5]
[degradations]
blur3 = ["blur:sigma=3", { name = "noise", sigma = 0.02, seed = 4 }]
[settings]
size = [64, 48]
audio = "wav/{vcv}.wav"
lead_in_ms = 100
[naming]
folder = "{degradation}"
[outputs]
webm = true
frames = "exr-half"
trial_lists = { lists = 2, seed = 3 }
""",
        )
    )
    assert len(d.stimuli) == 12 and d.trial_lists == {"lists": 2, "seed": 3}
    by_id = {s.id: s for s in d.stimuli}
    none = by_id["aba_none_av-200ms"]
    assert none.stem == "none/aba_none_av-200ms" and none.degradation == ()
    assert none.condition is None
    blur3 = by_id["ada_blur3_av150.5ms"]
    assert [str(x) for x in blur3.degradation] == ["blur:sigma=3", "noise:sigma=0.02,seed=4"]
    assert blur3.condition == "blur3" and blur3.stem == "blur3/ada_blur3_av150.5ms"
    inline = by_id["aba_blur-sigma-6_av-200ms"]  # written 6.0: one canonical spelling
    assert [str(x) for x in inline.degradation] == ["blur:sigma=6"]
    assert inline.levels["degradation"] == "blur:sigma=6"
    s = blur3.settings
    assert s.audio == str((tmp_path / "wav" / "ada.wav").resolve())  # the pattern, filled
    assert none.settings.audio.endswith("aba.wav")
    assert (s.audio_offset_ms, s.lead_in_ms, s.webm, s.frames) == (150.5, 100.0, True, "exr-half")
    assert design_mod.load_design(write(tmp_path, "[factors]\nconsonant = ['b']\n[outputs]\n"
                                        "frames = true\n", "f.toml")).stimuli[0].settings.frames == "png8"  # fmt: skip


@pytest.mark.parametrize(
    "text, key, words",
    [
        (
            '[factors]\nconsonant = ["b"]\ndegradation = ["none", "blur3"]\n'
            '[degradations]\nblur3 = ["blurr:sigma=3"]',
            "degradations.blur3[0]",
            ["unknown degradation 'blurr'", "valid:", "bandpass"],
        ),
        (
            '[factors]\nconsonant = ["b"]\n[degradations]\nb = ["blur:sigm=3"]',
            "degradations.b[0]",
            ["no parameter 'sigm'", "sigma"],
        ),
        (
            '[factors]\nconsonant = ["b"]\n[degradations]\nb = [{ name = "blur", sigma = 900 }]',
            "degradations.b[0]",
            ["sigma=900", "0..500"],
        ),
        (
            '[factors]\nconsonant = ["b"]\n[degradations]\nb = ["blur"]',
            "degradations.b[0]",
            ["exactly one of sigma= or cpf="],
        ),
        (
            '[factors]\nconsonant = ["b"]\n[degradations]\nb = ["equalise:mean=0.2,rms=0.3", "blur:sigma=1"]',
            "degradations.b",
            ["equalise must come last"],
        ),
        ('[factors]\nconsonant = ["b"]\n[degradations]\nb = []', "degradations.b", ["non-empty"]),
        (
            '[factors]\nconsonant = ["b"]\n[degradations]\nnone = ["invert"]',
            "degradations.none",
            ["reserved"],
        ),
        (
            '[factors]\nconsonant = ["b"]\ndegradation = ["none", "blur4"]\n'
            '[degradations]\nblur3 = ["blur:sigma=3"]',
            "factors.degradation[1]",
            ["'blur4'", "blur3", "blur:sigma=3", "unknown degradation"],
        ),
        (
            '[factors]\nconsonant = ["b"]\n[settings]\ndegradation = "mosaic:block=1"',
            "settings.degradation",
            ["block=1", "outside 2..4096"],
        ),
        (
            '[factors]\nconsonant = ["b"]\n[settings]\naudio = "espeak-ng"',
            "settings.audio",
            ["'espeak-ng' is not a speech source", '"espeak", "mbrola", "recording"', ".wav"],
        ),
        (
            '[factors]\nconsonant = ["b"]\n[settings]\naudio = "none.wav"',
            "settings.audio",
            ["none.wav", "does not exist"],
        ),
        (
            '[factors]\nconsonant = ["b"]\n[settings]\naudio = "x.mp3"',
            "settings.audio",
            ["not a .wav"],
        ),
        (
            '[factors]\nconsonant = ["b", "d"]\n[settings]\naudio = "{vcv}.wav"',
            "settings.audio",
            ["for ada", "ada.wav", "does not exist"],
        ),
        (
            '[factors]\nconsonant = ["b"]\naudio_offset_ms = [0, 40]',
            "factors.audio_offset_ms",
            ["need audio", "audio ="],
        ),
        (
            '[factors]\nconsonant = ["b"]\n[outputs]\naudio = true',
            "outputs.audio",
            ["needs audio", 'audio = "speech.wav"', 'audio = "espeak"'],
        ),
        (
            '[factors]\nconsonant = ["b"]\n[settings]\naudio = "aba.wav"\n[outputs]\naudio = false',
            "outputs.audio",
            ["remove one"],
        ),
        (
            '[factors]\nconsonant = ["b"]\n[outputs]\nframes = "jpg"',
            "outputs.frames",
            ["png16", "tiff16", "exr-half", "exr-float"],
        ),
        (
            '[factors]\nconsonant = ["b"]\n[settings]\ndegradation = "invert"\n[outputs]\nframes = true',
            "outputs.frames",
            ["degraded versions get no frames", '"none"'],
        ),
        (
            '[factors]\nconsonant = ["b"]\n[outputs]\nwebm = "yes"',
            "outputs.webm",
            ["true or false"],
        ),
        (
            '[factors]\nconsonant = ["b"]\n[outputs]\nvideo = "webm"',
            "outputs.video",
            ["webm = true"],
        ),
        (
            '[factors]\nconsonant = ["b"]\n[outputs]\ntrial_lists = { lits = 2 }',
            "outputs.trial_lists.lits",
            ["lists, seed"],
        ),
        (
            '[factors]\nconsonant = ["b"]\n[outputs]\ntrial_lists = { lists = -1 }',
            "outputs.trial_lists.lists",
            [">= 0"],
        ),
    ],
)
def test_degradation_audio_and_output_errors_cite_file_and_key(tmp_path, text, key, words):
    wav(tmp_path / "aba.wav")
    message = error_of(tmp_path, text)
    assert f"key '{key}'" in message, message
    for w in words:
        assert w in message, message


def test_a_stereo_or_8_bit_wav_is_refused_with_the_conversion(tmp_path):
    wav(tmp_path / "st.wav", channels=2)
    message = error_of(tmp_path, '[factors]\nconsonant = ["b"]\naudio = ["st.wav"]')
    assert "factors.audio[0]" in message and "mono" in message and "ffmpeg -i" in message


def test_shipped_example_is_small_complete_and_valid(tmp_path):
    proc = lipstim("batch", "--example")
    assert proc.returncode == 0, proc.stderr
    text = proc.stdout
    data = tomllib.loads(text)
    assert set(data) >= {"experiment", "factors", "settings", "naming", "outputs"}
    assert "# degradation = [" in text and "# audio = " in text  # shown, commented out
    d = load_design(write(tmp_path, text, "example.toml"))
    assert 6 <= len(d.stimuli) <= 12
    assert len({s.id for s in d.stimuli}) == len(d.stimuli)
    # a VCV x audio-offset experiment, its speech from espeak-ng (no file besides itself)
    assert data["settings"]["audio"] == "espeak"
    assert [s.id for s in d.stimuli[:3]] == ["aba_av-100ms", "aba_av0ms", "aba_av100ms"]
    # its commented degradation lines, switched on, are a valid design too
    on = [
        line[2:] if line.startswith(("# degradation =", "# [degradations]", "# blur3", "# mouth",
                                     '# id = "{vcv}_av{audio_offset_ms}ms_{degradation}"'))
        else "" if line.startswith('id = "{vcv}_av{audio_offset_ms}ms"')
        else line
        for line in text.splitlines()
    ]  # fmt: skip
    d = load_design(write(tmp_path, "\n".join(on), "example-degraded.toml"))
    assert len(d.stimuli) == 3 * 3 * 3 and d.stimuli[1].id == "aba_av-100ms_blur3"
    assert [str(x) for x in d.stimuli[2].degradation] == ["mosaic:block=8"]


def test_dry_run_lists_ids_and_invalid_designs_exit_1(tmp_path):
    path = write(tmp_path, '[factors]\nconsonant = ["b", "d"]\nview = ["front", "mouth"]\n')
    proc = lipstim("batch", path, "--dry-run")
    assert proc.returncode == 0, proc.stderr
    for sid in ("aba_front", "aba_mouth", "ada_front", "ada_mouth"):
        assert sid in proc.stdout
    assert "4 stimuli" in proc.stdout
    assert not (tmp_path / "aba_front.mp4").exists()

    degraded = write(
        tmp_path, '[factors]\nconsonant = ["b", "d"]\ndegradation = ["none", "invert"]\n', "d.toml"
    )
    proc = lipstim("batch", degraded, "--dry-run")
    assert proc.returncode == 0, proc.stderr
    assert "aba_invert" in proc.stdout and "4 stimuli" in proc.stdout
    assert "2 render(s): each degraded version is made from the render" in proc.stdout

    bad = write(tmp_path, '[factors]\nconsonant = ["b"]\nview = ["side"]\n', "bad.toml")
    proc = lipstim("batch", bad, "-o", tmp_path / "out")
    assert proc.returncode == 1
    assert proc.stderr.count("\n") == 1 and "factors.view" in proc.stderr
    assert "Traceback" not in proc.stderr and not (tmp_path / "out").exists()

    for args in ((), (path,), (path, "--workers", "2", "--dask", "local:2")):
        proc = lipstim("batch", *args)
        assert proc.returncode == 2, (args, proc.stderr)


def test_batch_help_teaches_by_example():
    proc = lipstim("batch", "--help")
    assert proc.returncode == 0
    for text in ("lipstim batch --example", "--dry-run", "--dask local:4", "--workers", "example"):
        assert text in proc.stdout, text


def test_dry_run_opens_the_files_the_design_names(tmp_path):
    """--dry-run checks what the run would: a face file that is not valid TOML is refused
    (it used to pass the dry run and fail the real one)."""
    (tmp_path / "bad_face.toml").write_text("not = [toml")
    design = tmp_path / "d.toml"
    design.write_text('[factors]\nconsonant = ["b"]\n[settings]\nface = "bad_face.toml"\n')
    proc = lipstim("batch", design, "--dry-run")
    assert proc.returncode == 1
    assert "bad_face.toml: invalid TOML" in proc.stderr and "aba" not in proc.stdout
