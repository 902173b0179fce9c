"""Property tests over random VCV and CVCV strings and speaking rates 0.5x-2x, both methods:
tracks stay within their channel bounds and their targets' range, are C1-continuous, and
the posed lips never pass through each other."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from coarticulation.blending import make_tracks, methods
from coarticulation.rules import load_rules
from stimuli.face import measures as m
from visemes.durations import time_phonemes
from visemes.inventory import load_inventory
from visemes.targets import load_targets

INVENTORY = load_inventory()
VOWELS = sorted(s for s, p in INVENTORY.items() if p.is_vowel)
CONSONANTS = sorted(s for s, p in INVENTORY.items() if not p.is_vowel and s != "sil")
CHANNELS = {c.name: c for c in load_rules("rules", load_targets()).channels}

vowel = st.sampled_from(VOWELS)
consonant = st.sampled_from(CONSONANTS)
utterance = st.one_of(
    st.tuples(vowel, consonant, vowel),  # VCV
    st.tuples(consonant, vowel, consonant, vowel),  # CVCV
)
rate = st.floats(min_value=0.5, max_value=2.0, allow_nan=False)
method = st.sampled_from(tuple(methods()))


def segments(symbols, r):
    return time_phonemes([(s, 1 if INVENTORY[s].is_vowel else None) for s in symbols], rate=r)


def second_differences(tracks) -> np.ndarray:
    v = tracks.values
    return np.abs(v[2:] - 2 * v[1:-1] + v[:-2]).max(axis=0)


@settings(max_examples=60, deadline=None)
@given(utterance, rate, method)
def test_tracks_are_bounded_and_c1(symbols, r, name):
    segs = segments(symbols, r)
    coarse = make_tracks(segs, fps="500", method=name)
    fine = make_tracks(segs, fps="1000", method=name)
    assert fine.channels == coarse.channels
    targets = coarse.params["segment_targets"]
    for j, channel in enumerate(fine.channels):
        ch = CHANNELS[channel]
        col = fine.values[:, j]
        assert ch.lo <= col.min() and col.max() <= ch.hi, channel
        # Both methods only ever mix the segments' targets: no overshoot.
        lo = min(t["values"][channel] for t in targets)
        hi = max(t["values"][channel] for t in targets)
        assert lo - 1e-9 <= col.min() and col.max() <= hi + 1e-9, channel
    # C1: the second difference of a C1 track with bounded curvature shrinks 4x when the
    # step halves; at a corner (a jump in slope) it only halves.  Require <= 0.4.
    d_coarse, d_fine = second_differences(coarse), second_differences(fine)
    for j, channel in enumerate(fine.channels):
        if d_coarse[j] > 1e-9:
            assert d_fine[j] <= 0.4 * d_coarse[j], (channel, d_fine[j] / d_coarse[j])


def test_c1_check_catches_a_corner():
    # The check above is not vacuous: a track with a slope jump fails it.
    from fractions import Fraction

    from coarticulation.tracks import Tracks

    def corner(fps):
        t = np.arange(0, 1000 // (1000 // fps)) / fps
        return Tracks(Fraction(fps), ("x",), np.abs(t - 0.5003)[:, None])

    ratio = second_differences(corner(1000))[0] / second_differences(corner(500))[0]
    assert ratio > 0.4


@settings(max_examples=15, deadline=None)
@given(utterance, rate, method)
def test_posed_lips_never_interpenetrate(face, symbols, r, name):
    tracks = make_tracks(segments(symbols, r), fps="30", method=name)
    gaps = [m.min_lip_gap_mm(face, face.pose(tracks.frame(n))) for n in range(tracks.n_frames)]
    assert min(gaps) >= 0.0


def test_cohen_massaro_chunking_is_exact(monkeypatch):
    from coarticulation import cohen_massaro1993

    segs = segments(("AA", "B", "IY", "K", "UW", "S", "AA"), 1.0)
    whole = make_tracks(segs, fps="100", method="cohen-massaro-1993")
    monkeypatch.setattr(cohen_massaro1993, "CHUNK_ELEMENTS", 50)
    chunked = make_tracks(segs, fps="100", method="cohen-massaro-1993")
    assert np.array_equal(whole.values, chunked.values)
