"""Design files: expansion, ids, validation errors that cite file, key and allowed values.

No rendering here: these tests only read design files.
"""

from __future__ import annotations

import dataclasses
import tomllib

import pytest

from conftest import run_lipstim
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


@pytest.mark.parametrize(
    "text, key, words",
    [
        ('[factorz]\nconsonant = ["b"]', "factorz", ["allowed: experiment, factors"]),
        (
            '[factors]\nconsonant = ["b"]\nlighting = ["x"]',
            "factors.lighting",
            ["allowed:", "view"],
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


def test_factors_the_renderer_lacks_are_refused_clearly(tmp_path):
    fields = design_mod.settings_fields()
    for key, field in (("audio_offset_ms", "audio_offset_ms"), ("degradation", "degradation")):
        if field in fields:
            continue  # this version supports it; see the pass-through test
        message = error_of(tmp_path, f'[factors]\nconsonant = ["b"]\n{key} = [0]')
        assert f"factor {key} is not supported by this version" in message
        assert f"factors.{key}" in message
    if "audio" not in fields:
        message = error_of(tmp_path, '[factors]\nconsonant = ["b"]\n[outputs]\naudio = true')
        assert "outputs.audio" in message and "not supported" in message


def test_factors_pass_through_to_settings_fields_when_they_exist(tmp_path, monkeypatch):
    # A Settings with the fields other engineers are adding: the same design table maps the
    # design keys onto them, with no change to the batch code.
    base = design_mod.Settings
    extra = [("audio_offset_ms", float, 0.0), ("degradation", str, "none"), ("audio", bool, False)]
    wider = dataclasses.make_dataclass(
        "Settings",
        [
            (f, t, dataclasses.field(default=d))
            for f, t, d in extra
            if f not in {g.name for g in dataclasses.fields(base)}
        ],
        bases=(base,),
    )
    monkeypatch.setattr(design_mod, "Settings", wider)
    d = load_design(
        write(
            tmp_path,
            '[factors]\nconsonant = ["b"]\naudio_offset_ms = [-200, 0, 150.5]\n'
            'degradation = ["none", "blur-4"]\n[outputs]\naudio = true\n',
        )
    )
    got = [(s.id, s.settings.audio_offset_ms, s.settings.degradation) for s in d.stimuli]
    assert got[0] == ("aba_av-200ms_none", -200, "none")
    assert got[-1] == ("aba_av150.5ms_blur-4", 150.5, "blur-4")
    assert all(s.settings.audio is True for s in d.stimuli)


def test_shipped_example_is_small_complete_and_valid(tmp_path):
    proc = run_lipstim("batch", "--example")
    assert proc.returncode == 0, proc.stderr
    text = proc.stdout
    data = tomllib.loads(text)
    assert set(data) >= {"experiment", "factors", "settings", "naming", "outputs"}
    assert "# audio_offset_ms = [" in text  # kept, commented out, until audio lands
    d = load_design(write(tmp_path, text, "example.toml"))
    assert 6 <= len(d.stimuli) <= 12
    assert len({s.id for s in d.stimuli}) == len(d.stimuli)


def test_dry_run_lists_ids_and_invalid_designs_exit_1(tmp_path):
    path = write(tmp_path, '[factors]\nconsonant = ["b", "d"]\nview = ["front", "mouth"]\n')
    proc = run_lipstim("batch", path, "--dry-run")
    assert proc.returncode == 0, proc.stderr
    for sid in ("aba_front", "aba_mouth", "ada_front", "ada_mouth"):
        assert sid in proc.stdout
    assert "4 stimuli" in proc.stdout
    assert not (tmp_path / "aba_front.mp4").exists()

    bad = write(tmp_path, '[factors]\nconsonant = ["b"]\nview = ["side"]\n', "bad.toml")
    proc = run_lipstim("batch", bad, "-o", tmp_path / "out")
    assert proc.returncode == 1
    assert proc.stderr.count("\n") == 1 and "factors.view" in proc.stderr
    assert "Traceback" not in proc.stderr and not (tmp_path / "out").exists()

    for args in ((), (path,), (path, "--workers", "2", "--dask", "local:2")):
        proc = run_lipstim("batch", *args)
        assert proc.returncode == 2, (args, proc.stderr)


def test_batch_help_teaches_by_example():
    proc = run_lipstim("batch", "--help")
    assert proc.returncode == 0
    for text in ("lipstim batch --example", "--dry-run", "--dask local:4", "--workers", "example"):
        assert text in proc.stdout, text
