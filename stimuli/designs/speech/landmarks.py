"""Acoustic landmarks of a stop consonant in speech audio: the closure onset and the release
burst, in samples and seconds.

The detector (parameters in ``data/landmarks.toml``):

1. pre-emphasis: the second difference ``d[n] = x[n] - 2 x[n-1] + x[n-2]`` (+12 dB per
   octave; the voice bar of a voiced closure, below 500 Hz, falls ~30 dB relative to a
   3 kHz burst);
2. energy: the mean of ``d**2`` over ``window_ms`` windows, in dB: centred (to find the
   closure), forward-looking (``[n, n + w)``, for the onset) and backward-looking
   (``(n - w, n]``, for the burst), so that neither landmark is pulled early by the window;
3. the search region runs from the middle of the vowel before the consonant to the middle
   of the vowel after it (from the segments); the reference level ``L`` is its loudest
   centred window, the threshold ``T = L - floor_db``;
4. the **closure** is the longest run of centred windows below ``T`` (at least
   ``min_closure_ms``);
5. the **onset** is the first sample of the closure's start where the forward window is below
   ``T`` (the vowel's energy has stopped); the **release** is the first sample, from 2
   windows before the run's end on, where the backward window reaches ``T`` again (the burst
   has begun).

Measured on espeak-ng 1.51 (en-us) VCV tokens with b d g p t k ch j in a, i, u contexts: the
closure's 95th-percentile level lies 7 to 23 dB under ``T`` and the burst's peak 4 to 24 dB
over it.  The resolution is a fraction of a window (the backward window crosses ``T`` within
``w * 10**((T - B) / 10)`` of the burst's first sample, where ``B`` is the burst level: under
0.5 ms here).  This is lipstim's own detector, in the spirit of landmark detection (Stevens
2002, "Toward a model for lexical access based on acoustic landmarks", JASA 111:1872): abrupt
changes of broadband energy mark the closure and the release.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from visemes.datafiles import load_table
from visemes.errors import LipstimError

KEYS = ("window_ms", "floor_db", "min_closure_ms")
FLOOR = 1e-3  # energy floor before the log (int16 units squared): digital silence is -30 dB


@dataclass(frozen=True)
class LandmarkParams:
    """Detector parameters: window (ms), floor below the loudest window (dB), shortest
    closure (ms), and the table they came from."""

    window_ms: float = 2.0
    floor_db: float = 25.0
    min_closure_ms: float = 10.0
    origin: str = "built-in"

    def as_dict(self) -> dict:
        return {
            "window_ms": self.window_ms,
            "floor_db": self.floor_db,
            "min_closure_ms": self.min_closure_ms,
            "table": self.origin,
            "emphasis": "second difference",
        }


def load_params(name_or_path: str | Path = "landmarks") -> LandmarkParams:
    """The ``[stop]`` table of a landmarks TOML (shipped name or path); unknown keys are
    errors naming the file and key."""
    table = load_table("stimuli.designs", name_or_path)
    stop = table.section("stop")
    unknown = sorted(set(stop) - set(KEYS))
    if unknown:
        raise table.error(f"stop.{unknown[0]}", f"unknown key; valid: {', '.join(KEYS)}")
    return LandmarkParams(
        window_ms=table.number(stop, "window_ms", "stop", lo=0.1, hi=20.0),
        floor_db=table.number(stop, "floor_db", "stop", lo=3.0, hi=80.0),
        min_closure_ms=table.number(stop, "min_closure_ms", "stop", lo=1.0, hi=500.0),
        origin=table.origin,
    )


@dataclass(frozen=True)
class StopLandmarks:
    """A stop's closure onset and release (burst), as sample indices at ``rate`` Hz.

    ``reference_db`` is the loudest centred window of the search region, ``threshold_db``
    the level the closure stays under, ``closure_db`` the closure's median level and
    ``burst_db`` the loudest backward window in the 5 ms after the release (all dB re 1
    int16 unit squared, second-differenced)."""

    onset_sample: int
    release_sample: int
    rate: int
    reference_db: float
    threshold_db: float
    closure_db: float
    burst_db: float

    @property
    def onset_s(self) -> float:
        return self.onset_sample / self.rate

    @property
    def release_s(self) -> float:
        return self.release_sample / self.rate

    def as_dict(self) -> dict:
        return {
            "onset_sample": self.onset_sample,
            "release_sample": self.release_sample,
            "rate_hz": self.rate,
            "onset_s": round(self.onset_s, 9),
            "release_s": round(self.release_s, 9),
            "closure_ms": round(1000 * (self.release_sample - self.onset_sample) / self.rate, 3),
            "reference_db": round(self.reference_db, 2),
            "threshold_db": round(self.threshold_db, 2),
            "closure_median_db": round(self.closure_db, 2),
            "burst_peak_db": round(self.burst_db, 2),
        }


def _moving_energy(power: np.ndarray, w: int, where: str) -> np.ndarray:
    """dB of the mean of ``power`` over a ``w``-sample window starting at, ending at or
    centred on each sample (shorter at the ends)."""
    c = np.concatenate([[0.0], np.cumsum(power)])
    n = np.arange(len(power))
    if where == "forward":
        lo, hi = n, np.minimum(n + w, len(power))
    elif where == "backward":
        lo, hi = np.maximum(n - w + 1, 0), n + 1
    else:
        lo = np.maximum(n - w // 2, 0)
        hi = np.minimum(n - w // 2 + w, len(power))
    return 10.0 * np.log10((c[hi] - c[lo]) / np.maximum(hi - lo, 1) + FLOOR)


def _longest_run(mask: np.ndarray) -> tuple[int, int]:
    """``(start, end)`` of the longest run of True in ``mask`` (end exclusive); (0, 0) if
    none.  The first such run on a tie."""
    padded = np.concatenate([[False], mask, [False]]).astype(np.int8)
    edges = np.flatnonzero(np.diff(padded))
    starts, ends = edges[::2], edges[1::2]
    if len(starts) == 0:
        return 0, 0
    k = int(np.argmax(ends - starts))
    return int(starts[k]), int(ends[k])


def find_stop(
    samples: np.ndarray,
    rate: int,
    region: tuple[float, float],
    params: LandmarkParams | None = None,
) -> StopLandmarks | None:
    """The closure onset and burst of the stop inside ``region`` (seconds), or None when the
    region holds no closure of at least ``min_closure_ms``.

    Parameters
    ----------
    samples : (n,) int16 (or float) mono speech.
    rate : Hz.
    region : (start, end) in seconds: from the middle of the vowel before the stop to the
        middle of the vowel after it.
    params : detector parameters (default: the shipped ``landmarks`` table).
    """
    p = params or load_params()
    x = np.asarray(samples, dtype=np.float64)
    d = np.diff(x, n=2, prepend=[0.0, 0.0])
    power = d * d
    w = max(1, round(p.window_ms * rate / 1000))
    lo = max(0, round(region[0] * rate))
    hi = min(len(x), round(region[1] * rate))
    if hi - lo < 2 * w:
        raise LipstimError(
            f"the search region {region[0]:.4f}-{region[1]:.4f} s for a stop's burst is "
            "shorter than two analysis windows; check the segments"
        )
    centred = _moving_energy(power, w, "centred")
    reference = float(centred[lo:hi].max())
    threshold = reference - p.floor_db
    start, end = _longest_run(centred[lo:hi] < threshold)
    if end - start < p.min_closure_ms * rate / 1000:
        return None
    start, end = start + lo, end + lo
    forward = _moving_energy(power, w, "forward")
    onset = start
    while onset > lo and forward[onset - 1] < threshold:
        onset -= 1
    backward = _moving_energy(power, w, "backward")
    first = max(onset + 1, end - 2 * w)
    loud = np.flatnonzero(backward[first:hi] >= threshold)
    if len(loud) == 0:
        return None
    release = first + int(loud[0])
    burst = float(backward[release : release + max(1, round(0.005 * rate))].max())
    return StopLandmarks(
        onset_sample=int(onset),
        release_sample=int(release),
        rate=int(rate),
        reference_db=reference,
        threshold_db=threshold,
        closure_db=float(np.median(centred[start:end])),
        burst_db=burst,
    )
