"""Natural eye blinks: a seeded schedule that keeps clear of consonant closures and releases.

The model (parameters in ``coarticulation/data/blinks.toml``, loaded by :func:`load_blink_params`
by name or path; all times in seconds):

* **Rate and intervals.**  Blink peaks form a renewal process: each peak-to-peak interval is
  ``min_interval_s + Gamma(interval_shape, theta)`` with ``theta`` chosen so that the mean
  interval is ``60 / rate_per_min`` (15/min: 4 s).  The process is *stationary*: the clip
  starts at a random phase of it (the first peak is a uniform fraction of a length-biased
  interval), so a clip of T seconds has ``T * rate / 60`` blinks on average however short it
  is, rather than none in its first second.  Bentivoglio et al. (1997) report about 17
  blinks/min at rest, more in conversation and far fewer while reading; the default 15/min
  and the shifted-gamma form are lipstim's choices (the paper gives rates, not this form).
* **One blink.**  Its duration (lids leave the open position until they are open again) is
  drawn uniformly from ``[duration_min_s, duration_max_s]`` (0.15..0.25 s, inside the
  100..300 ms of a full spontaneous blink).  The lids close during the first
  ``close_fraction`` of it and reopen during the rest; each phase is a cosine ease,
  ``v = peak_closure * (1 + cos(pi * u)) / 2`` with ``u`` the distance from the peak over the
  phase's length, so the lids are still at both ends and at the peak, and with the default
  third/two thirds the closing is twice as fast as the opening.  VanderWerf et al. (2003)
  describe the fast down phase and slower up phase of blinks; the one-third split is our
  reading of that, not a value from the paper.  Peaks fall on frame instants, so the frame
  at a peak shows exactly ``peak_closure`` (1: the lids shut).
* **Protected windows.**  For every segment whose inventory kind is a consonant
  (:data:`visemes.inventory.CONSONANT_KINDS`: stop, affricate, fricative, nasal, liquid,
  glide), the instants of its start (closure or constriction onset) and its end (release)
  are protected: no part of a blink, ``[start, end]`` of it, comes within ``guard_ms`` of
  either (a blink may touch a window's edge).  Vowels and silences are not protected.
* **Clip edges.**  A blink starts at or after frame 0's time and ends at or before the last
  frame's, so none is cut by the clip's start or end.
* **Postponing.**  A blink whose scheduled peak would break a window or an edge is moved to
  the earliest frame instant where it fits (a speaker holds a blink back over an articulation
  and blinks in the next pause: our interpretation); the next interval runs from where it
  actually fell.  A blink that fits nowhere before the end is dropped, and so are the later
  ones: a window so wide that nothing fits gives no blinks, not an error.  So dense speech
  blinks less often than the table's rate, and in its pauses.

Random numbers: numpy's ``default_rng(SeedSequence([seed, *words]))``, ``words`` the eight
32-bit words of the sha256 of the timeline's key (:func:`timeline_key`: every segment's label,
start and end, the frame count and the frame rate).  The same seed and timeline give the same
blinks; stimuli that say different things (or the same at another timing) get different
ones from one seed; stimuli that differ only in how they are shown (face, view, lighting,
degradation, a McGurk pair's audio offset) blink alike.  A continuum's steps share one key
(:func:`shared_key`, the continuum's name), so their blinks do not change at the category
boundary where the steps' phoneme labels do.  Draw order: the first interval
(a uniform to pick the length-biased mixture's part, its gamma, the uniform phase), then per
blink its duration, then the interval to the next.

Blinks go into the ``eyelid_close_l`` and ``eyelid_close_r`` channels together
(:func:`apply_blinks`), combined with any value already there by the maximum, so an
expression that narrows the eyes still holds between blinks.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import numpy as np

from coarticulation.timebase import fps_string, parse_fps
from coarticulation.tracks import Tracks
from visemes.datafiles import load_table
from visemes.errors import LipstimError
from visemes.inventory import CONSONANT_KINDS, load_inventory
from visemes.segments import SILENCE, Segment

MODES = ("natural", "none")
DEFAULT_MODE = "natural"
DEFAULT_TABLE = "blinks"
CHANNELS = ("eyelid_close_l", "eyelid_close_r")
LABEL = "blink"  # the label of a blink's interval in the TextGrid's blinks tier
TIER = "blinks"
MAX_GUARD_MS = 10_000.0
MAX_SEED = 2**63 - 1
GENERATOR = "numpy default_rng(SeedSequence([seed, *the 8 32-bit words of sha256(stimulus_key)]))"
PROTECTED = (
    "no part of a blink within guard_ms of the start (closure onset) or end (release) of any "
    f"consonant segment (inventory kinds {', '.join(CONSONANT_KINDS)}); every blink inside "
    "[first frame, last frame]"
)

# key -> (lowest, highest) allowed
KEYS = {
    "rate_per_min": (0.1, 120.0),
    "interval_shape": (0.5, 100.0),
    "min_interval_s": (0.05, 60.0),
    "duration_min_s": (0.02, 2.0),
    "duration_max_s": (0.02, 2.0),
    "close_fraction": (0.05, 0.95),
    "peak_closure": (0.01, 1.0),
    "guard_ms": (0.0, MAX_GUARD_MS),
}


@dataclass(frozen=True)
class BlinkParams:
    """The schedule's parameters (see the module docstring); ``origin`` is the table read."""

    rate_per_min: float
    interval_shape: float
    min_interval_s: float
    duration_min_s: float
    duration_max_s: float
    close_fraction: float
    peak_closure: float
    guard_ms: float
    origin: str

    def record(self) -> dict:
        """The parameters as the sidecar records them."""
        return {key: getattr(self, key) for key in KEYS}


@dataclass(frozen=True)
class Blink:
    """One blink, in seconds on the video's timeline: the lids leave the open position at
    ``start``, are shut at ``peak`` (a frame instant, frame ``peak_frame``) and open again at
    ``end``."""

    start: float
    peak: float
    end: float
    peak_frame: int

    @property
    def duration(self) -> float:
        """``end - start``, seconds."""
        return self.end - self.start

    def as_dict(self) -> dict:
        """Times to the microsecond (as the TextGrid writes them)."""
        return {
            "start": round(self.start, 6),
            "peak": round(self.peak, 6),
            "end": round(self.end, 6),
            "duration_s": round(self.duration, 6),
            "peak_frame": self.peak_frame,
        }


@dataclass(frozen=True)
class Schedule:
    """The blinks of one timeline, with what made them."""

    blinks: tuple[Blink, ...]
    params: BlinkParams
    seed: int
    key: str  # sha256 hex of the key text (timeline_key or shared_key)
    windows: tuple[tuple[float, float], ...]  # protected (lo, hi), seconds, sorted
    key_of: str = "the timed phonemes (label, start, end), the frame count and the frame rate"

    def intervals(self) -> list[tuple[float, float, str]]:
        """``(start, end, "blink")`` per blink: the TextGrid tier's labelled intervals."""
        return [(b.start, b.end, LABEL) for b in self.blinks]

    def record(self) -> dict:
        """The sidecar's ``blinks`` record: mode, seed, key, generator, table, parameters,
        the protected windows and every blink."""
        return {
            "mode": "natural",
            "seed": self.seed,
            "stimulus_key": self.key,
            "stimulus_key_of": f"sha256 of {self.key_of}",
            "generator": GENERATOR,
            "table": self.params.origin,
            "params": self.params.record(),
            "channels": list(CHANNELS),
            "protected": PROTECTED,
            "protected_windows": [[round(a, 6), round(b, 6)] for a, b in self.windows],
            "count": len(self.blinks),
            "blinks": [b.as_dict() for b in self.blinks],
        }


# --- checking what the user gives ------------------------------------------------------------


def check_mode(mode: str) -> str:
    """``mode`` if it is one of :data:`MODES`, else a one-line LipstimError listing them."""
    if mode not in MODES:
        raise LipstimError(f"unknown blinks mode {mode!r}; valid: {', '.join(MODES)}")
    return mode


def check_guard(guard_ms: float) -> float:
    """The protected half-window in ms, a finite number 0..10000, as a float."""
    ok = isinstance(guard_ms, int | float) and not isinstance(guard_ms, bool)
    if not ok or not math.isfinite(guard_ms) or not 0.0 <= guard_ms <= MAX_GUARD_MS:
        raise LipstimError(
            f"blink guard {guard_ms!r} ms must be a number of milliseconds from 0 to "
            f"{MAX_GUARD_MS:g} (e.g. --blink-guard-ms 150)"
        )
    return float(guard_ms)


def check_seed(seed: int) -> int:
    """The blink seed, a whole number 0..2**63 - 1."""
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
        raise LipstimError(
            f"blink seed {seed!r} must be a whole number from 0 to 2**63 - 1 (e.g. --blink-seed 1)"
        )
    return seed


def load_blink_params(
    name_or_path: str | Path = DEFAULT_TABLE, guard_ms: float | None = None
) -> BlinkParams:
    """Read and check a blink table (shipped ``blinks`` by name, or a path).

    ``guard_ms`` (not None) replaces the table's ``guard_ms``.  Raises LipstimError naming
    the file and key for an unknown or missing key, a value outside its range (KEYS), a
    ``duration_min_s`` above ``duration_max_s``, or a ``min_interval_s`` below
    ``duration_max_s`` or not below the mean interval ``60 / rate_per_min``.
    """
    table = load_table("coarticulation", name_or_path)
    for key in table.data:
        if key not in KEYS:
            raise table.error(key, f"unknown key; allowed: {', '.join(KEYS)}")
    v = {key: table.number(table.data, key, "", lo=lo, hi=hi) for key, (lo, hi) in KEYS.items()}
    if v["duration_min_s"] > v["duration_max_s"]:
        raise table.error("duration_min_s", f"{v['duration_min_s']:g} is above duration_max_s")
    if v["min_interval_s"] < v["duration_max_s"]:
        raise table.error(
            "min_interval_s",
            f"{v['min_interval_s']:g} is below duration_max_s ({v['duration_max_s']:g}); "
            "two blinks would overlap",
        )
    mean = 60.0 / v["rate_per_min"]
    if v["min_interval_s"] >= mean:
        raise table.error(
            "min_interval_s",
            f"{v['min_interval_s']:g} must be below the mean interval 60 / rate_per_min = "
            f"{mean:g} s",
        )
    if guard_ms is not None:
        v["guard_ms"] = check_guard(guard_ms)
    return BlinkParams(**v, origin=table.origin)


# --- the schedule ----------------------------------------------------------------------------


def protected_windows(segments: list[Segment], guard_s: float) -> list[tuple[float, float]]:
    """``(t - guard_s, t + guard_s)`` for ``t`` the start and the end of every consonant
    segment, seconds, sorted (overlapping windows are kept as they are)."""
    inventory = load_inventory()
    out = []
    for seg in segments:
        if seg.symbol == SILENCE:
            continue
        phoneme = inventory.get(seg.symbol)
        if phoneme is None:
            raise LipstimError(f"unknown phoneme '{seg.symbol}' in the segments to blink over")
        if phoneme.is_consonant:
            for t in (seg.start, seg.end):
                out.append((t - guard_s, t + guard_s))
    return sorted(out)


def timeline_key(segments: list[Segment], n_frames: int, fps: Fraction) -> str:
    """The text whose sha256 seeds a timeline's blinks with the user's seed: JSON of every
    segment's label, start and end (to the µs), the frame count and the frame rate."""
    rows = [[s.label, round(s.start, 6), round(s.end, 6)] for s in segments]
    return json.dumps(
        {"segments": rows, "frames": int(n_frames), "fps": fps_string(fps)},
        separators=(",", ":"),
    )


def shared_key(name: str, n_frames: int, fps: Fraction) -> str:
    """The key text of a stimulus whose set shares one schedule (a continuum's steps): JSON
    of the set's ``name``, the frame count and the frame rate."""
    return json.dumps(
        {"set": name, "frames": int(n_frames), "fps": fps_string(fps)}, separators=(",", ":")
    )


def _rng(seed: int, key: str) -> tuple[np.random.Generator, str]:
    digest = hashlib.sha256(key.encode("utf-8")).digest()
    words = [int.from_bytes(digest[i : i + 4], "little") for i in range(0, 32, 4)]
    return np.random.default_rng(np.random.SeedSequence([seed, *words])), digest.hex()


def _frame_time(k: int, fps: Fraction) -> float:
    return float(Fraction(k) / fps)


def _earliest_peak(t, close, open_, windows, fps, last) -> tuple[int, float] | None:
    """The first frame ``k`` with time ``p >= t`` at which a blink ``[p - close, p + open_]``
    lies inside ``[0, last]`` and touches no window's inside; None if there is none."""
    k = max(0, math.ceil(Fraction(t) * fps))
    while True:
        p = _frame_time(k, fps)
        start, end = p - close, p + open_
        if end > last:
            return None
        if start < 0.0:
            k = max(k + 1, math.ceil(Fraction(close) * fps))
            continue
        hit = next((w for w in windows if start < w[1] and end > w[0]), None)
        if hit is None:
            return k, p
        k = max(k + 1, math.ceil(Fraction(hit[1] + close) * fps))


def schedule_blinks(
    segments: list[Segment],
    n_frames: int,
    fps: str | Fraction,
    params: BlinkParams | None = None,
    seed: int = 0,
    shared: str | None = None,
) -> Schedule:
    """The blinks of a timeline of ``n_frames`` frames at ``fps`` whose phonemes are
    ``segments`` (seconds on the same timeline; none: no window is protected).

    Parameters
    ----------
    segments : list of Segment, the video's timed phonemes (s).
    n_frames : int, frames in the video; frame n is at n / fps.
    fps : the frame rate (exact).
    params : the blink table (default: the shipped one).
    seed : whole number 0..2**63 - 1.
    shared : the name of a set whose stimuli share one schedule (a continuum's steps, whose
        phoneme labels change at the category boundary): the key is :func:`shared_key`
        instead of :func:`timeline_key`.

    Returns
    -------
    Schedule : blinks in time order, never overlapping each other, a protected window or the
        clip's edges (module docstring).
    """
    fps = parse_fps(fps)
    params = params or load_blink_params()
    seed = check_seed(seed)
    if shared is None:
        text, key_of = timeline_key(segments, n_frames, fps), Schedule.key_of
    else:
        text = shared_key(shared, n_frames, fps)
        key_of = f"the set name {shared!r} (its stimuli blink alike), the frame count and rate"
    rng, key = _rng(seed, text)
    windows = protected_windows(segments, params.guard_ms / 1000.0)
    last = _frame_time(max(int(n_frames) - 1, 0), fps)
    mean = 60.0 / params.rate_per_min
    shift, shape = params.min_interval_s, params.interval_shape
    theta = (mean - shift) / shape
    # stationary start: a length-biased interval (x f(x) / mean, for x = shift + gamma: the
    # gamma part is Gamma(shape) with weight shift / mean, else Gamma(shape + 1)), then a
    # uniform phase of it
    bias = shape if rng.random() < shift / mean else shape + 1.0
    nominal = rng.random() * (shift + rng.gamma(bias, theta))
    blinks: list[Blink] = []
    while True:
        duration = rng.uniform(params.duration_min_s, params.duration_max_s)
        close = params.close_fraction * duration
        open_ = duration - close
        found = _earliest_peak(nominal, close, open_, windows, fps, last)
        if found is None:
            break
        k, p = found
        blinks.append(Blink(p - close, p, p + open_, k))
        nominal = p + shift + rng.gamma(shape, theta)
    return Schedule(tuple(blinks), params, seed, key, tuple(windows), key_of)


# --- the eyelid channels ---------------------------------------------------------------------


def closure(times: np.ndarray, blinks, peak_closure: float = 1.0) -> np.ndarray:
    """Eyelid closure of ``blinks`` at ``times``.

    Parameters
    ----------
    times : (N,) float64 seconds.
    blinks : iterable of Blink.
    peak_closure : the value at each peak (0..1).

    Returns
    -------
    (N,) float64 in [0, peak_closure]: per blink, ``(1 + cos(pi * (peak - t) / (peak -
    start))) / 2`` while closing and ``(1 + cos(pi * (t - peak) / (end - peak))) / 2`` while
    opening, times ``peak_closure``; 0 outside every blink.  At a peak it is exactly
    ``peak_closure``.
    """
    times = np.asarray(times, dtype=np.float64)
    out = np.zeros_like(times)
    for b in blinks:
        closing = (times >= b.start) & (times <= b.peak)
        u = (b.peak - times[closing]) / (b.peak - b.start)
        out[closing] = np.maximum(out[closing], 0.5 * (1.0 + np.cos(np.pi * u)))
        opening = (times > b.peak) & (times <= b.end)
        u = (times[opening] - b.peak) / (b.end - b.peak)
        out[opening] = np.maximum(out[opening], 0.5 * (1.0 + np.cos(np.pi * u)))
    return out * peak_closure


def apply_blinks(tracks: Tracks, schedule: Schedule) -> Tracks:
    """``tracks`` with ``schedule``'s blinks in :data:`CHANNELS`: each channel becomes the
    maximum of its value and the blink closure (channels it lacks are added, after the
    others, and are the closure alone).  The segments, method and params are kept."""
    lids = closure(tracks.times, schedule.blinks, schedule.params.peak_closure)
    channels = list(tracks.channels)
    values = tracks.values.copy()
    for name in CHANNELS:
        if name in channels:
            col = channels.index(name)
            values[:, col] = np.maximum(values[:, col], lids)
        else:
            channels.append(name)
            values = np.column_stack([values, lids])
    return Tracks(
        tracks.fps, tuple(channels), values, list(tracks.segments), tracks.method, tracks.params
    )
