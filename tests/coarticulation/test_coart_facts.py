"""Articulatory facts of the coarticulation issue, measured on the deformed default face.

Every number here is read off ``Face.pose(tracks.frame(n))`` through
``stimuli.face.measures`` (the geometry), never off the tracks.  Thresholds are the issue's;
where the issue gives none, the fact is an ordering.  Each fact is checked for both blending
methods.
"""

from __future__ import annotations

import numpy as np
import pytest

from coarticulation.blending import make_tracks, methods
from stimuli.face import measures as m
from visemes.parse import segments_from_input

METHODS = tuple(methods())


def during(face, text, symbol, measure, method, which=0, rate=1.0, fps="30"):
    """Values of ``measure`` at every frame shown during the ``which``-th ``symbol``."""
    tracks = make_tracks(segments_from_input(text, rate=rate), fps=fps, method=method)
    seg = [s for s in tracks.segments if s.symbol == symbol][which]
    times = tracks.times
    frames = np.flatnonzero((times >= seg.start) & (times < seg.end))
    assert len(frames) >= 2, f"{text}: too few frames during /{symbol}/"
    return np.array([measure(face, face.pose(tracks.frame(int(n)))) for n in frames])


def every_frame(face, text, measure, method, rate=1.0):
    tracks = make_tracks(segments_from_input(text, rate=rate), fps="30", method=method)
    return np.array([measure(face, face.pose(tracks.frame(n))) for n in range(tracks.n_frames)])


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("vowel", ["a", "i", "u"])
def test_bilabial_closure_whatever_the_vowel(face, method, vowel):
    text = f"{vowel}/b/{vowel}"
    assert during(face, text, "B", m.lip_aperture_mm, method).min() <= 0.5
    # Never negative anywhere: the whole inner-lip contour, every frame.
    assert every_frame(face, text, m.min_lip_gap_mm, method).min() >= 0.0


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("rate", [0.5, 2.0])
def test_bilabial_closure_holds_at_slow_and_fast_rates(face, method, rate):
    # At 2x the /b/ lasts 50 ms: sampled at 60 fps to see it on more than one frame.
    aperture = during(face, "a/b/a", "B", m.lip_aperture_mm, method, rate=rate, fps="60")
    assert aperture.min() <= 0.5
    assert every_frame(face, "a/b/a", m.min_lip_gap_mm, method, rate=rate).min() >= 0.0


@pytest.mark.parametrize("method", METHODS)
def test_open_vowel_opens_at_least_8_mm(face, method):
    for which in (0, 1):
        assert during(face, "a/b/a", "AA", m.lip_aperture_mm, method, which).max() >= 8.0


def _k_width(face, text, method):
    return during(face, text, "K", m.lip_width_mm, method).mean()


@pytest.mark.parametrize("method", METHODS)
def test_anticipatory_rounding_narrows_k_before_u(face, method):
    aku, aki = _k_width(face, "a/k/u", method), _k_width(face, "a/k/i", method)
    assert aku <= 0.95 * aki


@pytest.mark.parametrize("method", METHODS)
def test_carry_over_rounding_is_weaker_than_anticipatory(face, method):
    aku, aki = _k_width(face, "a/k/u", method), _k_width(face, "a/k/i", method)
    uka, ika = _k_width(face, "u/k/a", method), _k_width(face, "i/k/a", method)
    assert uka < ika
    assert (ika - uka) / ika < (aki - aku) / aki


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("consonant", ["b", "d"])
def test_jaw_opening_follows_vowel_height(face, method, consonant):
    peak = {
        v: during(face, f"{v}/{consonant}/{v}", sym, m.jaw_deg, method).max()
        for v, sym in (("a", "AA"), ("e", "EH"), ("i", "IY"))
    }
    assert peak["a"] > peak["e"] > peak["i"]
    assert peak["a"] - peak["i"] >= 2.0
    gap = {
        v: during(face, f"{v}/{consonant}/{v}", sym, m.incisor_gap_mm, method).max()
        for v, sym in (("a", "AA"), ("e", "EH"), ("i", "IY"))
    }
    assert gap["a"] > gap["e"] > gap["i"]


@pytest.mark.parametrize("method", METHODS)
def test_consonant_jaw_follows_the_vowels_around_it(face, method):
    aka = during(face, "a/k/a", "K", m.jaw_deg, method).mean()
    iki = during(face, "i/k/i", "K", m.jaw_deg, method).mean()
    assert aka > iki + 2.0


@pytest.mark.parametrize("method", METHODS)
def test_sibilants_raise_the_jaw(face, method):
    s_jaw = during(face, "a/s/a", "S", m.jaw_deg, method).mean()
    t_jaw = during(face, "a/t/a", "T", m.jaw_deg, method).mean()
    assert s_jaw < t_jaw - 3.0
    s_gap = during(face, "a/s/a", "S", m.incisor_gap_mm, method).mean()
    t_gap = during(face, "a/t/a", "T", m.incisor_gap_mm, method).mean()
    assert s_gap < t_gap


@pytest.mark.parametrize("method", METHODS)
def test_rounding_spreads_forward_across_consonants(face, method):
    # "stew": /s t/ before /u/ round early (protruded, narrower) compared with before /a/.
    for symbol in ("S", "T"):
        stu = during(face, "s/t/u", symbol, m.lip_protrusion_mm, method).mean()
        sta = during(face, "s/t/a", symbol, m.lip_protrusion_mm, method).mean()
        assert stu > sta + 1.0, symbol
        w_stu = during(face, "s/t/u", symbol, m.lip_width_mm, method).mean()
        w_sta = during(face, "s/t/a", symbol, m.lip_width_mm, method).mean()
        assert w_stu < w_sta, symbol


@pytest.mark.parametrize("method", METHODS)
def test_faster_speech_undershoots_gradually(face, method):
    # The peak jaw opening of /a/ (the lower of its two peaks in /aba/) falls steadily from
    # rate 0.5 to 2, and the vowel still opens wide at 2x: graded undershoot, not breakage.
    rates = [0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0]
    peaks = [
        min(during(face, "a/b/a", "AA", m.jaw_deg, method, w, r, fps="120").max() for w in (0, 1))
        for r in rates
    ]
    assert all(b <= a + 0.05 for a, b in zip(peaks, peaks[1:], strict=False)), peaks
    assert peaks[-1] < peaks[0] - 0.3, peaks
    aperture_fast = during(face, "a/b/a", "AA", m.lip_aperture_mm, method, 1, 2.0).max()
    assert aperture_fast >= 8.0


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(("text", "symbol"), [("a/f/a", "F"), ("a/v/a", "V")])
def test_labiodentals_reach_lower_lip_to_incisor_contact(face, method, text, symbol):
    assert during(face, text, symbol, m.lip_to_incisor_mm, method).min() <= 1.0


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(("text", "symbol"), [("a/th/a", "TH"), ("a/dh/a", "DH")])
def test_dentals_show_the_tongue_tip(face, method, text, symbol):
    assert during(face, text, symbol, m.tongue_tip_mm, method).max() >= 0.0
