"""coarticulation: exact frame times, cosine easing, keyframe rules, track files."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from coarticulation.blending import make_tracks
from coarticulation.timebase import frame_count, frame_times, parse_fps
from coarticulation.tracks import Tracks
from coarticulation.waters_parke import cosine_ease
from visemes.errors import LipstimError
from visemes.parse import segments_from_input


def test_fps_fractions_are_exact():
    assert parse_fps("30000/1001") == Fraction(30000, 1001)
    assert parse_fps("29.97") == Fraction(30000, 1001)
    assert parse_fps(25) == 25
    t = frame_times(30001, Fraction(30000, 1001))
    assert t[1] == 1001 / 30000
    assert t[30000] == 1001.0  # frame 30000 at exactly 1001 s
    assert frame_count(1.0, Fraction(30)) == 30
    assert frame_count(1.14, Fraction(30)) == 35  # ceil(34.2)
    with pytest.raises(LipstimError, match="not a number or fraction"):
        parse_fps("fast")


def test_cosine_ease_hand_values():
    kt, kv = np.array([0.0, 1.0]), np.array([2.0, 6.0])
    # x(s) = 2 + 4 (1 - cos(pi s)) / 2
    assert cosine_ease(np.array([0.5]), kt, kv)[0] == pytest.approx(4.0)
    assert cosine_ease(np.array([0.25]), kt, kv)[0] == pytest.approx(
        2 + 4 * (1 - math.cos(math.pi / 4)) / 2
    )
    assert cosine_ease(np.array([-1.0, 2.0]), kt, kv).tolist() == [2.0, 6.0]


@pytest.fixture(scope="module")
def aba():
    return make_tracks(segments_from_input("a/b/a"), fps="30")


def test_bilabial_closure_is_held(aba):
    b = next(s for s in aba.segments if s.symbol == "B")
    jaw = aba.channel("jaw_deg")
    inside = (aba.times >= b.start) & (aba.times <= b.end)
    assert inside.sum() >= 3
    assert np.all(jaw[inside] == 0.0)
    vowel = next(s for s in aba.segments if s.symbol == "AA")
    at_mid = np.argmin(np.abs(aba.times - vowel.midpoint))
    assert jaw[at_mid] > 13.0  # target 14 deg peaks at the vowel midpoint


def test_tracks_are_smooth_and_bounded(aba):
    v = aba.values
    assert v.min() >= 0.0 and aba.channel("jaw_deg").max() <= 14.0 + 1e-12
    fine = make_tracks(aba.segments, fps="1000")
    d1 = np.diff(fine.channel("jaw_deg")) * 1000  # deg/s
    # C1: between 1 ms samples the velocity changes by under 4 % of its peak (a corner in
    # the track would jump by a large fraction of it).
    assert np.max(np.abs(np.diff(d1))) < 0.04 * np.max(np.abs(d1))


def test_weak_consonant_takes_neighbours_lip_shape():
    tr = make_tracks(segments_from_input("i/d/u"), fps="100")
    d = next(s for s in tr.segments if s.symbol == "D")
    k = np.argmin(np.abs(tr.times - d.midpoint))
    oo, ris = tr.channel("orbicularis_oris")[k], tr.channel("risorius_l")[k]
    # /d/'s own lip target is neutral (0); its lips are mid-way between /i/ and /u/.
    assert 0.1 < oo < 0.9 and 0.05 < ris < 0.65


def test_unknown_method_and_keyword_list_valid_ones():
    segs = segments_from_input("a/b/a")
    with pytest.raises(LipstimError, match="unknown blending method 'magic'; valid: waters-parke"):
        make_tracks(segs, method="magic")
    with pytest.raises(LipstimError, match="no parameter stiffness; valid: weak_threshold"):
        make_tracks(segs, stiffness=2)


def test_params_are_recorded(aba):
    assert aba.method == "waters-parke"
    assert aba.params["weak_threshold"] == 0.5
    assert aba.params["table"].endswith("waters-parke.toml")


def test_csv_round_trip_is_exact(tmp_path, aba):
    p = tmp_path / "aba.tracks.csv"
    p.write_text(aba.to_csv())
    back = Tracks.from_csv(p)
    assert back.fps == 30 and back.channels == aba.channels
    assert np.array_equal(back.values, aba.values)
    assert p.read_text().splitlines()[0] == "time," + ",".join(aba.channels)


def test_csv_errors_name_file_and_line(tmp_path, aba):
    p = tmp_path / "bad.csv"
    lines = aba.to_csv().splitlines()
    lines[3] = lines[3].rsplit(",", 1)[0] + ",abc"
    p.write_text("\n".join(lines))
    last = aba.channels[-1]
    with pytest.raises(LipstimError, match=rf"bad.csv, line 4, column '{last}': 'abc'"):
        Tracks.from_csv(p)
    lines[3] = lines[3].rsplit(",", 1)[0] + ",nan"
    p.write_text("\n".join(lines))
    with pytest.raises(LipstimError, match="line 4.*tracks must be finite"):
        Tracks.from_csv(p)


def test_nan_in_a_track_is_rejected():
    with pytest.raises(LipstimError, match="track 'b' has a non-finite value at frame 1"):
        Tracks(Fraction(30), ("a", "b"), np.array([[0.0, 0.0], [0.0, np.nan]]))
