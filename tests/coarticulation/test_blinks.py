"""Natural eye blinks (coarticulation/blinks.py): the schedule's rate, durations and profile,
the protected windows around consonants, seeds, the eyelid channels, the table's checks, and
what the stimulus pipeline makes of them (tracks; Settings checks).  No rendering here: see
tests/stimuli/designs/test_blinks_render.py."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from coarticulation.blending import make_tracks
from coarticulation.blinks import (
    CHANNELS,
    apply_blinks,
    closure,
    load_blink_params,
    schedule_blinks,
)
from coarticulation.tracks import Tracks
from visemes.errors import LipstimError
from visemes.inventory import load_inventory
from visemes.parse import segments_from_input
from visemes.segments import Segment

FPS = Fraction(30)


def long_utterance(minutes: float, vowel_s=1.0, consonant_s=0.1, symbol="B") -> list[Segment]:
    """Vowel, consonant, vowel ... for ``minutes``: room for blinks between the consonants."""
    out, t, k = [], 0.0, 0
    while t < minutes * 60:
        d, sym = (vowel_s, "AA") if k % 2 == 0 else (consonant_s, symbol)
        out.append(Segment(sym, round(t, 6), round(t + d, 6), 1 if sym == "AA" else None))
        t, k = t + d, k + 1
    return out


def n_frames(segments) -> int:
    return math.ceil(segments[-1].end * FPS)


def windows(segments, guard_s):
    """The protected windows, worked out here from the inventory (kinds other than vowel,
    diphthong and silence are consonants)."""
    inventory = load_inventory()
    out = []
    for s in segments:
        kind = inventory[s.symbol].kind
        if kind not in ("vowel", "diphthong", "silence"):
            out += [(s.start - guard_s, s.start + guard_s), (s.end - guard_s, s.end + guard_s)]
    return out


UTTERANCES = {
    "aba": segments_from_input("a/b/a"),
    "abadaga": segments_from_input("a/b/a/d/a/g/a"),
    "text": segments_from_input("The quick brown fox, jumps over. The lazy dog."),
    "long": long_utterance(2.0),
    "fricatives": long_utterance(1.0, vowel_s=0.6, consonant_s=0.2, symbol="S"),
}


def test_rate_over_a_long_utterance_is_10_to_20_a_minute():
    segments = long_utterance(10.0)
    minutes = segments[-1].end / 60
    rates = [
        len(schedule_blinks(segments, n_frames(segments), FPS, seed=seed).blinks) / minutes
        for seed in range(40)
    ]
    assert all(10.0 <= r <= 20.0 for r in rates), rates
    # the table's 15/min, less a little for the blinks postponed past a consonant
    assert 13.0 <= float(np.mean(rates)) <= 15.5


def test_a_short_clip_blinks_as_often_as_its_share_of_the_rate():
    # stationary start: a 2 s clip has 2 * 15 / 60 = 0.5 blinks on average, not none
    segments = [Segment("sil", 0.0, 2.0)]
    counts = [len(schedule_blinks(segments, 60, FPS, seed=s).blinks) for s in range(400)]
    assert 0.38 <= float(np.mean(counts)) <= 0.55


def test_durations_are_100_to_300_ms_and_intervals_respect_the_refractory_minimum():
    p = load_blink_params()
    segments = long_utterance(5.0)
    blinks = schedule_blinks(segments, n_frames(segments), FPS, seed=3).blinks
    assert len(blinks) > 40
    for b in blinks:
        assert 0.1 <= b.duration <= 0.3
        assert p.duration_min_s - 1e-12 <= b.duration <= p.duration_max_s + 1e-12
        assert b.peak - b.start == pytest.approx(p.close_fraction * b.duration, abs=1e-9)
    peaks = np.array([b.peak for b in blinks])
    assert np.diff(peaks).min() >= p.min_interval_s - 1e-9
    assert all(a.end <= b.start for a, b in zip(blinks, blinks[1:], strict=False))


def test_the_profile_closes_faster_than_it_opens_and_reaches_1():
    segments = [Segment("sil", 0.0, 30.0)]
    blink = schedule_blinks(segments, 900, FPS, seed=1).blinks[0]
    t = np.union1d(np.linspace(blink.start - 0.05, blink.end + 0.05, 20001), [blink.peak])
    v = closure(t, [blink])
    assert v.max() == 1.0 and v[t == blink.peak][0] == 1.0
    assert v[t < blink.start].max() == 0.0 and v[t > blink.end].max() == 0.0
    closing, opening = (t >= blink.start) & (t <= blink.peak), t >= blink.peak
    assert np.all(np.diff(v[closing]) >= 0) and np.all(np.diff(v[opening]) <= 0)
    assert blink.peak - blink.start < blink.end - blink.peak  # closes in less time ...
    speed = np.abs(np.diff(v)) / np.diff(t)
    assert speed[closing[1:]].max() > 1.8 * speed[opening[1:]].max()  # ... about twice as fast
    # the lids are still at both ends and at the peak (cosine eases)
    for at in (blink.start, blink.peak, blink.end):
        near = np.abs(t[1:] - at) < 0.001
        assert speed[near].max() < 0.05 * speed.max(), at


@pytest.mark.parametrize("name", sorted(UTTERANCES))
@pytest.mark.parametrize("guard_ms", [0.0, 50.0, 150.0, 400.0])
def test_no_blink_enters_a_protected_window_or_leaves_the_clip(name, guard_ms):
    segments = UTTERANCES[name]
    n = n_frames(segments)
    last = float(Fraction(n - 1) / FPS)
    params = load_blink_params(guard_ms=guard_ms)
    found = 0
    for seed in range(25):
        schedule = schedule_blinks(segments, n, FPS, params, seed=seed)
        for b in schedule.blinks:
            assert 0.0 <= b.start and b.end <= last
            assert b.peak == float(Fraction(b.peak_frame) / FPS)  # peaks on frame instants
            for lo, hi in windows(segments, guard_ms / 1000):
                assert b.end <= lo or b.start >= hi, (seed, b, lo, hi)
        found += len(schedule.blinks)
    if guard_ms <= 150.0 or name == "long":
        assert found > 0  # the check saw blinks (400 ms leaves no room in the short ones)


def test_a_guard_so_wide_that_nothing_fits_gives_no_blinks():
    segments = long_utterance(1.0)
    # windows 3 s wide, consonants 1.1 s apart, the first and last 1 s from the clip's edges
    params = load_blink_params(guard_ms=1500.0)
    for seed in range(20):
        assert schedule_blinks(segments, n_frames(segments), FPS, params, seed=seed).blinks == ()
    params = load_blink_params(guard_ms=10_000.0)
    assert schedule_blinks(UTTERANCES["aba"], 35, FPS, params, seed=2).blinks == ()


def test_same_seed_same_blinks_other_seed_or_utterance_other_blinks():
    segments = UTTERANCES["long"]
    n = n_frames(segments)
    a = schedule_blinks(segments, n, FPS, seed=7)
    assert a == schedule_blinks(segments, n, FPS, seed=7)
    assert a.blinks != schedule_blinks(segments, n, FPS, seed=8).blinks
    other = long_utterance(2.0, vowel_s=0.999)
    assert a.blinks != schedule_blinks(other, n_frames(other), FPS, seed=7).blinks
    # the key is the timeline's phonemes: aba and ada (same timing) blink differently
    aba, ada = segments_from_input("a/b/a"), segments_from_input("a/d/a")
    assert schedule_blinks(aba, 35, FPS).key != schedule_blinks(ada, 35, FPS).key


def test_blinks_combine_with_the_eyelid_channels_by_max_and_add_them_if_missing():
    tracks = make_tracks(segments_from_input("a/b/a"), fps=FPS)
    assert not set(CHANNELS) & set(tracks.channels)
    seed = next(s for s in range(100) if schedule_blinks(tracks.segments, 35, FPS, seed=s).blinks)
    schedule = schedule_blinks(tracks.segments, tracks.n_frames, FPS, seed=seed)
    blinked = apply_blinks(tracks, schedule)
    assert blinked.channels == (*tracks.channels, *CHANNELS)
    np.testing.assert_array_equal(blinked.values[:, : len(tracks.channels)], tracks.values)
    peak = schedule.blinks[0].peak_frame
    assert blinked.channel("eyelid_close_l")[peak] == blinked.channel("eyelid_close_r")[peak] == 1
    # an expression's narrowed eyes (0.2) stay, and the blink still shuts them
    values = np.column_stack([tracks.values, np.full(tracks.n_frames, 0.2)])
    narrowed = Tracks(FPS, (*tracks.channels, "eyelid_close_l"), values, tracks.segments)
    both = apply_blinks(narrowed, schedule)
    lids = closure(tracks.times, schedule.blinks)
    np.testing.assert_array_equal(both.channel("eyelid_close_l"), np.maximum(0.2, lids))
    np.testing.assert_array_equal(both.channel("eyelid_close_r"), lids)
    assert both.channel("eyelid_close_l")[peak] == 1.0


def test_plan_timeline_with_none_leaves_the_tracks_as_they_were():
    from stimuli.designs.pipeline.stimulus import Settings, plan_timeline

    for text in ("a/b/a", "a/b/a/d/a/g/a"):
        plain = make_tracks(segments_from_input(text), fps="30")
        none = plan_timeline(text, Settings(blinks="none"))
        assert none.blinks is None and none.tracks.channels == plain.channels
        np.testing.assert_array_equal(none.tracks.values, plain.values)
    # with lead-in and lead-out: natural only adds the eyelid channels to what none gives
    kw = {"lead_in_ms": 2000.0, "lead_out_ms": 3000.0}
    none = plan_timeline("a/b/a", Settings(blinks="none", **kw))
    for seed in range(10):
        natural = plan_timeline("a/b/a", Settings(blink_seed=seed, **kw))
        k = len(none.tracks.channels)
        assert natural.tracks.channels == (*none.tracks.channels, *CHANNELS)
        np.testing.assert_array_equal(natural.tracks.values[:, :k], none.tracks.values)
        np.testing.assert_array_equal(
            natural.tracks.channel("eyelid_close_l"),
            closure(natural.tracks.times, natural.blinks.blinks),
        )
        # scheduled over the whole video: the lead-in's silence is no protected window
        assert (
            natural.blinks.key
            == schedule_blinks(natural.tracks.segments, natural.frame_count, FPS, seed=seed).key
        )


def test_a_bad_table_names_the_file_and_key(tmp_path):
    good = (
        "rate_per_min = 15.0\ninterval_shape = 2.0\nmin_interval_s = 1.0\n"
        "duration_min_s = 0.15\nduration_max_s = 0.25\nclose_fraction = 0.3333\n"
        "peak_closure = 1.0\nguard_ms = 150.0\n"
    )
    path = tmp_path / "b.toml"
    path.write_text(good)
    assert load_blink_params(path).rate_per_min == 15.0
    assert load_blink_params(path).origin == str(path)
    cases = [
        (good.replace("rate_per_min = 15.0", "rate_per_min = 500.0"), "'rate_per_min'"),
        (good.replace("guard_ms = 150.0", "guard_ms = -1.0"), "'guard_ms'"),
        (good.replace("close_fraction = 0.3333", 'close_fraction = "third"'), "must be a number"),
        (good.replace("peak_closure = 1.0\n", ""), "'peak_closure': missing"),
        (good + "blink_colour = 2\n", "'blink_colour': unknown key; allowed: rate_per_min"),
        (good.replace("min_interval_s = 1.0", "min_interval_s = 0.2"), "would overlap"),
        (good.replace("min_interval_s = 1.0", "min_interval_s = 5.0"), "mean interval"),
        (good.replace("duration_min_s = 0.15", "duration_min_s = 0.3"), "'duration_min_s'"),
        ("rate_per_min = = 3\n", "invalid TOML"),
    ]
    for text, message in cases:
        path.write_text(text)
        with pytest.raises(LipstimError) as exc:
            load_blink_params(path)
        assert str(path) in str(exc.value) and message in str(exc.value), str(exc.value)
        assert "\n" not in str(exc.value)
    with pytest.raises(LipstimError, match="no shipped table named 'nope'"):
        load_blink_params("nope")


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"blinks": "sometimes"}, "unknown blinks mode 'sometimes'; valid: natural, none"),
        ({"blink_guard_ms": float("nan")}, "blink guard nan ms must be a number"),
        ({"blink_guard_ms": -5.0}, "blink guard -5.0 ms must be a number"),
        ({"blink_guard_ms": float("inf")}, "from 0 to 10000"),
        ({"blink_seed": -1}, "blink seed -1 must be a whole number"),
        ({"blink_seed": 1.5}, "blink seed 1.5 must be a whole number"),
        ({"blink_seed": True}, "blink seed True must be a whole number"),
        ({"blink_table": "nope"}, "no shipped table named 'nope'"),
    ],
)
def test_bad_blink_settings_are_one_line_errors_before_any_work(change, message):
    from stimuli.designs.pipeline.stimulus import Settings, check_settings, plan_timeline

    s = Settings(**change)
    for check in (lambda: check_settings(s), lambda: plan_timeline("a/b/a", s)):
        with pytest.raises(LipstimError) as exc:
            check()
        assert message in str(exc.value) and "\n" not in str(exc.value)


def test_the_record_lists_every_blink_with_the_parameters_and_seed():
    segments = UTTERANCES["long"]
    schedule = schedule_blinks(segments, n_frames(segments), FPS, seed=5)
    record = schedule.record()
    assert record["mode"] == "natural" and record["seed"] == 5
    assert record["table"] == "coarticulation:data/blinks.toml"
    assert record["params"] == {
        "rate_per_min": 15.0,
        "interval_shape": 2.0,
        "min_interval_s": 1.0,
        "duration_min_s": 0.15,
        "duration_max_s": 0.25,
        "close_fraction": 0.3333,
        "peak_closure": 1.0,
        "guard_ms": 150.0,
    }
    assert record["count"] == len(record["blinks"]) == len(schedule.blinks) > 0
    for row, b in zip(record["blinks"], schedule.blinks, strict=True):
        assert row == {
            "start": round(b.start, 6),
            "peak": round(b.peak, 6),
            "end": round(b.end, 6),
            "duration_s": round(b.duration, 6),
            "peak_frame": b.peak_frame,
        }
