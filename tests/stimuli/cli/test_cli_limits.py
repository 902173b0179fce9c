"""Counts, durations and products past their bound (docs/limits.md) are refused before any
work starts, with the bound in the one-line error and nothing written."""

from __future__ import annotations

import pytest

from conftest import assert_one_line_error, lipstim
from visemes.limits import MAX_LISTS, MAX_STEPS, MAX_STEPS_PER_AXIS, MAX_STIMULI


def test_steps_lists_utterance_and_design_size_are_bounded(tmp_path):
    out = tmp_path / "out"
    assert_one_line_error(lipstim("continuum", "b", "d", "--steps", "100000", "-o", out / "c"),
             f"--steps on one axis is 100000, more than the {MAX_STEPS_PER_AXIS}")  # fmt: skip
    assert_one_line_error(lipstim("continuum", "b", "d", "--sweep", "lip_rounding=0:1", "--steps", "40x40",
                     "-o", out / "g"), f"--steps 40x40 in all is 1600, more than the {MAX_STEPS}")  # fmt: skip
    assert_one_line_error(lipstim("vcv", "--consonants", "b", "--vowels", "a", "--lists", "1000000000",
                     "-o", out / "v"), f"--lists is 1000000000, more than the {MAX_LISTS}")  # fmt: skip
    segments = tmp_path / "long.csv"
    segments.write_text("symbol,start,end\nAA,0,1e12\n")
    assert_one_line_error(lipstim("say", "--segments", segments, "-o", out / "s.mp4"),
             "the utterance ends at 1e+12 s, later than the 3600 s")  # fmt: skip
    factors = {"consonant": 10, "vowel": 3, "view": 4, "rate": 10, "crf": 15, "blink_seed": 11}
    levels = {
        "consonant": '["b","d","g","p","t","k","m","n","f","v"]',
        "vowel": '["a","i","u"]',
        "view": '["front","profile","mouth","three-quarter"]',
        "rate": "[" + ",".join(f"{0.8 + 0.1 * k:.1f}" for k in range(10)) + "]",
        "crf": "[" + ",".join(str(10 + k) for k in range(15)) + "]",
        "blink_seed": "[" + ",".join(str(k) for k in range(11)) + "]",
    }
    design = tmp_path / "big.toml"
    design.write_text("[factors]\n" + "".join(f"{k} = {v}\n" for k, v in levels.items()))
    size = 1
    for n in factors.values():
        size *= n
    assert size > MAX_STIMULI
    assert_one_line_error(lipstim("batch", design, "--dry-run", "-o", out / "b"),
             f"the factors make {size} stimuli, more than the {MAX_STIMULI}")  # fmt: skip
    lists = tmp_path / "lists.toml"
    lists.write_text('[factors]\nconsonant = ["b"]\n[outputs]\ntrial_lists = { lists = 5000 }\n')
    assert_one_line_error(lipstim("batch", lists, "--dry-run", "-o", out / "l"),
             "key 'outputs.trial_lists.lists': 5000 lists is more than the 1000")  # fmt: skip
    assert not out.exists() or not any(p.is_file() for p in out.rglob("*"))


def test_make_tracks_refuses_a_long_or_nan_utterance():
    from coarticulation.blending import make_tracks
    from visemes.errors import LipstimError
    from visemes.segments import Segment

    for end in (3600.5, float("nan")):
        with pytest.raises(LipstimError, match="lipstim allows"):
            make_tracks([Segment("AA", 0.0, end)])
