"""Design files with continuum steps, speech audio and McGurk pairs: expansion, names,
recipes, input hashes and errors that cite the file and key.

Nothing is rendered here (speech is synthesised with the real espeak-ng where a test needs
it).  Expected values are worked out by hand from the design (names, alphas 0, 1/2, 1, step
counts), or from the library called directly (espeak-ng's version), never from an earlier
run of the batch.
"""

from __future__ import annotations

import ctypes.util

import pytest

from stimuli.batch.design import load_design
from stimuli.batch.tasks import groups, stimulus_keys
from visemes.errors import LipstimError

needs_espeak = pytest.mark.skipif(
    ctypes.util.find_library("espeak-ng") is None, reason="libespeak-ng is not installed"
)
VERSIONS = {"lipstim": "test"}  # the software versions only need to be the same each time


def write(tmp_path, text, name="exp.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def hashes(path) -> dict[str, str]:
    design = load_design(path)
    found, _, _ = stimulus_keys(design.stimuli, VERSIONS)
    return {s.id: h for s, h in zip(design.stimuli, found, strict=True)}


CONTINUUM = """
[continuum]
from = "b"
to = "d"
steps = 3
[factors]
vowel = ["a", "i"]
step = "all"
[settings]
size = [64, 48]
"""


def test_a_continuum_design_expands_every_step_in_each_vowel_context(tmp_path):
    d = load_design(write(tmp_path, CONTINUUM))
    ids = [s.id for s in d.stimuli]
    assert ids == ["aba-ada_s1", "aba-ada_s2", "aba-ada_s3", "ibi-idi_s1", "ibi-idi_s2", "ibi-idi_s3"]  # fmt: skip
    assert d.factors["step"] == [1, 2, 3]  # "all" is every step of the axis
    alphas = [s.recipe.step.alpha for s in d.stimuli]
    assert alphas == [0.0, 0.5, 1.0, 0.0, 0.5, 1.0]  # linear: k / (n - 1)
    s = d.stimuli[4]
    assert s.levels == {"vowel": "i", "step": 2}
    assert s.text == "continuum i/b/i -> i/d/i alpha 0.5"
    assert s.recipe.plan.context.spelled == "i_i" and s.recipe.kind == "continuum"
    record = s.recipe.record()
    assert (record["first"], record["second"], record["index"]) == ("i/b/i", "i/d/i", [1])
    assert record["axes"][0]["positions"] == [0.0, 0.5, 1.0]
    assert s.settings.audio is None and s.settings.size == (64, 48)


def test_step_subsets_sweeps_and_two_axes(tmp_path):
    one = load_design(
        write(
            tmp_path,
            '[continuum]\nfrom = "b"\nsweep = "lip_rounding=0:1"\nsteps = 5\n'
            "[factors]\nsweep_step = [1, 3, 5]\n",
        )
    )
    assert [s.id for s in one.stimuli] == ["aba_w1", "aba_w3", "aba_w5"]
    assert [s.recipe.record()["sweeps"] for s in one.stimuli] == [
        {"lip_rounding": 0.0},
        {"lip_rounding": 0.5},
        {"lip_rounding": 1.0},
    ]
    grid = load_design(
        write(
            tmp_path,
            '[continuum]\nfrom = "b"\nto = "d"\nsweep = ["lip_rounding=0:1"]\nsteps = [3, 2]\n'
            '[factors]\nstep = [1, 3]\nsweep_step = "all"\n[settings]\nview = "mouth"\n',
            "grid.toml",
        )
    )
    assert [s.id for s in grid.stimuli] == ["aba-ada_s1_w1", "aba-ada_s1_w2", "aba-ada_s3_w1", "aba-ada_s3_w2"]  # fmt: skip
    last = grid.stimuli[-1].recipe
    assert (last.step.alpha, last.record()["sweeps"]) == (1.0, {"lip_rounding": 1.0})
    fixed = load_design(
        write(tmp_path, CONTINUUM.replace('step = "all"\n', "") + "step = 2\n", "fixed.toml")
    )
    assert [s.id for s in fixed.stimuli] == ["aba-ada_s2", "ibi-idi_s2"]


def test_a_changed_spacing_changes_every_step_s_hash(tmp_path):
    linear = hashes(write(tmp_path, CONTINUUM, "a.toml"))
    assert linear == hashes(write(tmp_path, CONTINUUM, "b.toml"))  # stable
    aperture = CONTINUUM.replace("steps = 3", 'steps = 3\nspacing = "aperture"')
    d = load_design(write(tmp_path, aperture, "c.toml"))
    alpha = d.stimuli[1].recipe.step.alpha
    assert 0.5 < alpha < 1  # the aperture grows slowly at first (docs/designs.md, section 7)
    spaced = hashes(write(tmp_path, aperture, "c.toml"))
    assert set(spaced) == set(linear)
    assert all(spaced[k] != linear[k] for k in linear)  # the endpoints' records change too
    # the alphas themselves are in the hash: the same record with another alpha differs
    assert d.stimuli[1].recipe.record()["axes"][0]["positions"][1] == alpha


def test_each_step_is_one_render_that_its_degraded_versions_share(tmp_path):
    d = load_design(
        write(
            tmp_path,
            CONTINUUM.replace("[settings]", 'degradation = ["none", "invert"]\n[settings]'),
        )
    )
    assert len(d.stimuli) == 12
    found = groups(d.stimuli)
    assert [len(g.members) for g in found] == [2] * 6
    for g in found:
        a, b = (d.stimuli[i] for i in g.members)
        assert a.recipe == b.recipe and a.degradation == () and b.condition == "invert"


SPOKEN = """
[factors]
consonant = ["b", "d"]
audio_offset_ms = [-100, 100]
[settings]
audio = "espeak"
size = [64, 48]
"""


@needs_espeak
def test_an_espeak_design_makes_spoken_tokens_and_hashes_the_engine(tmp_path):
    from visemes.espeak import espeak_version

    d = load_design(write(tmp_path, SPOKEN))
    assert [s.id for s in d.stimuli] == ["aba_av-100ms", "aba_av100ms", "ada_av-100ms", "ada_av100ms"]  # fmt: skip
    s = d.stimuli[1]
    assert s.text == "a/b/a" and s.recipe.kind == "spoken" and s.recipe.token == "a/b/a"
    assert s.settings.audio is None and s.settings.audio_offset_ms == 100
    speech = s.recipe.record()["speech"]
    assert (speech["source"], speech["voice"]) == ("espeak", "en-us")  # the default voice
    assert speech["espeak_version"] == espeak_version()
    assert len(speech["landmarks_sha256"]) == 64
    base = hashes(write(tmp_path, SPOKEN, "a.toml"))
    voiced = hashes(write(tmp_path, SPOKEN + 'voice = "en-us"\n', "b.toml"))
    assert voiced == base  # the default voice, written out, is the same input
    other = hashes(write(tmp_path, SPOKEN + 'voice = "en-gb-x-rp"\n', "c.toml"))
    assert all(other[k] != base[k] for k in base)
    # another espeak-ng version is another input: the same stimulus hashes differently
    from dataclasses import replace

    from stimuli.batch.key import render_key

    digests = {"face": "f", "audio": None}
    older = replace(s.recipe, speech=replace(s.recipe.speech, engine=(("espeak_version", "1.50"),)))
    assert render_key(s, digests, VERSIONS) != render_key(
        replace(s, recipe=older), digests, VERSIONS
    )


@needs_espeak
def test_a_voice_factor_names_and_separates_its_stimuli(tmp_path):
    d = load_design(
        write(
            tmp_path,
            '[factors]\nconsonant = ["b"]\nvoice = ["en-us", "en-gb-x-rp"]\n[settings]\naudio = "espeak"\n',
        )
    )
    assert [s.id for s in d.stimuli] == ["aba_en-us", "aba_en-gb-x-rp"]
    assert len(groups(d.stimuli)) == 2  # same text and settings, different speech: two renders


MCGURK = """
[factors]
visual_consonant = ["b", "g"]
audio_consonant = ["b"]
audio_offset_ms = [0, 100]
[settings]
audio = "espeak"
size = [64, 48]
"""


@needs_espeak
def test_a_mcgurk_design_makes_pairs_named_visual_then_audio(tmp_path):
    d = load_design(write(tmp_path, MCGURK))
    assert [s.id for s in d.stimuli] == [
        "V-aba_A-aba_av0ms", "V-aba_A-aba_av100ms", "V-aga_A-aba_av0ms", "V-aga_A-aba_av100ms",
    ]  # fmt: skip
    s = d.stimuli[3]
    assert s.text == "visual a/g/a, audio a/b/a"
    p = s.recipe.pair
    assert (p.visual, p.audio, p.offset_ms, p.align, p.congruent) == ("a/g/a", "a/b/a", 100.0, "release", False)  # fmt: skip
    assert s.recipe.visual_timing == "source" and s.settings.audio_offset_ms == 100
    assert d.stimuli[0].recipe.pair.congruent
    onset = load_design(
        write(tmp_path, MCGURK + 'align = "onset"\nvowel = "i"\n', "onset.toml")
    ).stimuli[3]
    assert onset.id == "V-igi_A-ibi_av100ms" and onset.recipe.pair.align == "onset"
    a, b = hashes(tmp_path / "exp.toml"), hashes(tmp_path / "onset.toml")
    assert not set(a.values()) & set(b.values())


def recordings(folder, tokens=("a/b/a",)):
    """TOKEN.wav + TOKEN.TextGrid as a recording session and an aligner would leave them
    (here: espeak-ng's speech and its phoneme times, the TextGrid written by praatio)."""
    from conftest import write_praat_textgrid
    from stimuli.designs.speech.speech_audio import speech_audio, token_name
    from stimuli.encode.audio import write_wav

    folder.mkdir(exist_ok=True)
    for token in tokens:
        sp = speech_audio(token)
        write_wav(folder / f"{token_name(token)}.wav", sp.audio.samples, sp.audio.rate)
        write_praat_textgrid(folder / f"{token_name(token)}.TextGrid", sp.given_segments,
                             sp.audio.duration)  # fmt: skip
    return folder


@needs_espeak
def test_recordings_are_checked_read_and_hashed_by_their_bytes(tmp_path):
    rec = recordings(tmp_path / "rec")
    text = '[factors]\nconsonant = ["b"]\n[settings]\naudio = "recording"\nrecordings = "rec"\n'
    d = load_design(write(tmp_path, text))
    (s,) = d.stimuli
    speech = s.recipe.record()["speech"]
    assert speech["source"] == "recording" and speech["voice"] is None
    assert speech["recordings"] == str(rec.resolve())
    assert s.recipe.input_files() == (str(rec.resolve() / "aba.wav"), str(rec.resolve() / "aba.TextGrid"))  # fmt: skip
    before = hashes(tmp_path / "exp.toml")
    data = bytearray((rec / "aba.wav").read_bytes())
    data[-1] ^= 1  # one bit of the last sample
    (rec / "aba.wav").write_bytes(bytes(data))
    assert hashes(tmp_path / "exp.toml") != before
    (rec / "aba.TextGrid").unlink()
    with pytest.raises(LipstimError, match=r"key 'settings.audio'.*aba.TextGrid missing"):
        load_design(tmp_path / "exp.toml")


def error_of(tmp_path, text) -> str:
    path = write(tmp_path, text)
    with pytest.raises(LipstimError) as exc:
        load_design(path)
    message = str(exc.value)
    assert "\n" not in message and str(path) in message
    return message


STEPS3 = '[continuum]\nfrom = "b"\nto = "d"\nsteps = 3\n'


@pytest.mark.parametrize(
    "text, key, words",
    [
        (
            '[continuum]\nfrom = "b"\nto = "b"\nsteps = 3\n[factors]\nstep = "all"',
            "continuum.to",
            ["same consonant"],
        ),  # fmt: skip
        (
            '[continuum]\nfrom = "x"\nto = "d"\nsteps = 3\n[factors]\nstep = "all"',
            "continuum.from",
            ["'x' is not a consonant"],
        ),  # fmt: skip
        (
            '[continuum]\nto = "d"\nsteps = 3\n[factors]\nstep = "all"',
            "continuum.from",
            ["missing"],
        ),  # fmt: skip
        (
            '[continuum]\nfrom = "b"\nto = "d"\n[factors]\nstep = "all"',
            "continuum.steps",
            ["missing", "steps = 7"],
        ),  # fmt: skip
        (
            '[continuum]\nfrom = "b"\nto = "d"\nsteps = 1\n[factors]\nstep = "all"',
            "continuum.steps",
            ["at least 2"],
        ),  # fmt: skip
        ('[continuum]\nfrom = "b"\nsteps = 3\n[factors]\nstep = "all"', "continuum", ["no sweep"]),
        (
            '[continuum]\nfrom = "b"\nto = "d"\nsteps = 3\ncontext = "a-a"\n[factors]\nstep = "all"',
            "continuum.context",
            ["VOWEL_VOWEL"],
        ),  # fmt: skip
        (
            STEPS3 + 'spacing = "apperture"\n[factors]\nstep = "all"',
            "continuum.spacing",
            ["linear, aperture"],
        ),  # fmt: skip
        (
            STEPS3 + 'sweep = "lip_roundin=0:1"\n[factors]\nstep = "all"',
            "continuum.sweep[0]",
            ["no channel or dimension", "lip_rounding"],
        ),  # fmt: skip
        (
            STEPS3 + 'colour = "red"\n[factors]\nstep = "all"',
            "continuum.colour",
            ["unknown key", "from, to"],
        ),  # fmt: skip
        (STEPS3 + "[factors]\nstep = [1, 4]", "factors.step[1]", ["1..3"]),
        (
            STEPS3 + "[factors]\nsweep_step = [1]",
            "factors.sweep_step[0]",
            ["does not have", "step"],
        ),  # fmt: skip
        (STEPS3 + '[factors]\nview = ["front"]', "factors", ['step = "all"']),
        (
            STEPS3 + '[factors]\nstep = "all"\nconsonant = ["b"]',
            "factors.consonant",
            ["remove consonant"],
        ),  # fmt: skip
        (
            STEPS3 + 'context = "a_a"\n[factors]\nstep = "all"\nvowel = ["i"]',
            "factors.vowel",
            ["context sets the vowels"],
        ),  # fmt: skip
        (STEPS3 + '[settings]\nstep = "all"', "settings.step", ["under [factors]"]),
        (
            STEPS3 + '[factors]\nstep = "all"\n[settings]\naudio = "espeak"',
            "settings.audio",
            ["no speech of their own"],
        ),  # fmt: skip
        ('[factors]\nconsonant = ["b"]\nstep = [1]', "factors.step[0]", ["no [continuum] table"]),
        (
            '[factors]\nconsonant = ["b"]\n[settings]\nvoice = "en-gb-x-rp"',
            "settings.voice",
            ['audio = "espeak"'],
        ),  # fmt: skip
        (
            '[factors]\nconsonant = ["b"]\n[settings]\naudio = "recording"',
            "settings.audio",
            ['recordings = "DIR"'],
        ),  # fmt: skip
        (
            '[factors]\nconsonant = ["b"]\n[settings]\naudio = "espeak"\nrecordings = "."',
            "settings.recordings",
            ['audio = "recording"'],
        ),  # fmt: skip
        (
            '[factors]\nconsonant = ["b"]\n[settings]\naudio = "recording"\nrecordings = "nowhere"',
            "settings.recordings",
            ["does not exist"],
        ),  # fmt: skip
        (
            '[factors]\nconsonant = ["b"]\n[settings]\naudio = "mbrola"\nvoice = "en-us"',
            "settings.voice",
            ["not an MBROLA voice"],
        ),  # fmt: skip
        (
            '[factors]\nconsonant = ["b"]\n[settings]\naudio = "espeak"\nvoice = "mb-us1"',
            "settings.voice",
            ["is an MBROLA voice"],
        ),  # fmt: skip
        (
            '[factors]\ntext = ["a/b/a/d/a"]\n[settings]\naudio = "espeak"',
            "settings.audio",
            ["for abada", "vowel-consonant-vowel"],
        ),  # fmt: skip
        (
            '[factors]\nconsonant = ["b"]\nrate = [1.0, 1.5]\n[settings]\naudio = "recording"\nrecordings = "rec"',
            "factors.rate[1]",
            ["own timing"],
        ),  # fmt: skip
        (
            '[factors]\nvisual_consonant = ["g"]\n[settings]\naudio = "espeak"',
            "factors",
            ["add audio_consonant"],
        ),  # fmt: skip
        (
            '[factors]\nvisual_consonant = ["g"]\naudio_consonant = ["b"]',
            "settings.audio",
            ["missing", "needs speech"],
        ),  # fmt: skip
        (
            '[factors]\nvisual_consonant = ["g"]\naudio_consonant = ["b"]\n[settings]\naudio = "aba.wav"',
            "settings.audio",
            ["no phoneme times"],
        ),  # fmt: skip
        (
            '[factors]\nvisual_consonant = ["g"]\naudio_consonant = ["b"]\nconsonant = ["d"]\n[settings]\naudio = "espeak"',
            "factors.consonant",
            ["remove consonant"],
        ),  # fmt: skip
        (
            '[factors]\nconsonant = ["b"]\n[settings]\nalign = "onset"',
            "settings.align",
            ["McGurk pairs"],
        ),  # fmt: skip
        (
            '[factors]\nvisual_consonant = ["g"]\naudio_consonant = ["b"]\n[settings]\naudio = "espeak"\nalign = "burst"',
            "settings.align",
            ["release, onset"],
        ),  # fmt: skip
        (
            '[factors]\nvisual_consonant = ["g"]\naudio_consonant = ["b"]\naudio_offset_ms = [0, 2000]\n[settings]\naudio = "espeak"',
            "factors.audio_offset_ms[1]",
            ["within +-1000 ms"],
        ),  # fmt: skip
        (
            '[factors]\nvisual_consonant = ["g"]\naudio_consonant = ["b"]\naudio_offset_ms = [0, -450]\n[settings]\naudio = "espeak"',
            "factors.audio_offset_ms[1]",
            ["V-aga_A-aba_av-450ms: the speech of a/b/a would start", "add lead_in_ms = 167"],
        ),  # fmt: skip
    ],
)
def test_errors_cite_file_and_key(tmp_path, text, key, words):
    import numpy as np

    from stimuli.encode.audio import write_wav

    write_wav(tmp_path / "aba.wav", np.zeros(4800, np.int16), 48000)
    if 'recordings = "rec"' in text:
        if ctypes.util.find_library("espeak-ng") is None:
            pytest.skip("libespeak-ng is not installed")
        recordings(tmp_path / "rec")
    message = error_of(tmp_path, text)
    assert f"key '{key}'" in message, message
    for w in words:
        assert w in message, message
