"""The two blending methods against their published formulas, computed here by hand."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from coarticulation.blending import make_tracks
from visemes.inventory import load_inventory
from visemes.parse import segments_from_input

DATA = Path(__file__).resolve().parents[2] / "coarticulation" / "data"


def test_cohen_massaro_is_the_published_weighted_mean():
    # F(t) = sum D T / sum D, D = alpha exp(-theta |tau|^c), straight from the paper's
    # formula and the TOML's numbers, without the implementation's log-space normalisation.
    table = tomllib.loads((DATA / "cohen-massaro-1993.toml").read_text())
    inventory = load_inventory()
    tracks = make_tracks(segments_from_input("a/k/u"), fps="50", method="cohen-massaro-1993")
    shapes = tracks.params["segment_targets"]
    c = table["c"]
    for channel, group in (("jaw_deg", "jaw"), ("orbicularis_oris", "lips")):
        g = table["group"][group]
        for n in (5, 20, 28, 33, 45):
            t = n / 50
            num = den = 0.0
            for s in shapes:
                sym = s["symbol"].rstrip("012")
                centre = (s["start"] + s["end"]) / 2
                if sym == "sil":
                    cls, alpha = "silence", table["silence_alpha"]
                else:
                    cls = "vowel" if inventory[sym].is_vowel else "consonant"
                    d = s["dominance"][channel]
                    alpha = g["alpha_max"] if d == 1.0 else min(d / (1 - d), g["alpha_max"])
                side = "anticipatory" if t < centre else "carryover"
                dom = alpha * math.exp(-g[cls][side] * abs(t - centre) ** c)
                num += dom * s["values"][channel]
                den += dom
            assert tracks.channel(channel)[n] == pytest.approx(num / den, rel=1e-12, abs=1e-12)


def test_waters_parke_reaches_keyframes_and_undershoots_when_squeezed():
    table = tomllib.loads((DATA / "waters-parke.toml").read_text())
    full = table["full_reach_s"]
    # Rate 1: /a/ (0.22 s) reaches its 14 deg exactly at its midpoint.
    tracks = make_tracks(segments_from_input("a/b/a"), fps="100")
    a1, b, a2 = [s for s in tracks.segments if s.symbol in ("AA", "B")]
    jaw = tracks.channel("jaw_deg")
    assert jaw[round(a1.midpoint * 100)] == pytest.approx(14.0)
    assert jaw[round(a2.midpoint * 100)] == pytest.approx(14.0)
    # Rate 2: the second /a/ comes 0.055 s after the release (half of 0.11 s); it moves
    # 1 - (1 - 0.055 / 0.1)^2 of the way from the closed jaw (0 deg) to 14 deg.
    tracks = make_tracks(segments_from_input("a/b/a", rate=2.0), fps="1000")
    a1, b, a2 = [s for s in tracks.segments if s.symbol in ("AA", "B")]
    dt = a2.midpoint - b.end
    assert dt == pytest.approx(0.055)
    expect = 14.0 * (1 - (1 - dt / full) ** 2)
    k = round(a2.midpoint * 1000)
    assert tracks.channel("jaw_deg")[k] == pytest.approx(expect, abs=1e-9)
    # And it is the peak: the cosine ease has zero slope at a keyframe.
    jaw = tracks.channel("jaw_deg")
    inside = (tracks.times >= a2.start) & (tracks.times < a2.end)
    assert jaw[inside].max() == pytest.approx(expect, abs=1e-9)
    # The closure is held from onset to release whatever the rate.
    held = (tracks.times >= b.start) & (tracks.times <= b.end)
    assert np.all(jaw[held] == 0.0)
