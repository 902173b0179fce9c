"""The ``"waters-parke"`` blending method: the parser's targets as keyframes, cosine easing.

The context parser (:mod:`coarticulation.context`) gives every segment a target and a
dominance per channel.  Per channel, each segment then places keyframes:

* a silence: the neutral value, held, released ``silence_anticipation_s`` before speech;
* a segment with dominance below ``weak_threshold``: none (the channel passes through it,
  interpolated between its neighbours);
* a consonant with dominance at least ``hold_threshold`` (a bilabial closure, /f v/, a
  sibilant jaw): its target at its start and its end, held through the segment;
* any other segment (vowels, consonants whose shape the parser took from the context): its
  target at its midpoint.

Speaking rate: a midpoint keyframe only ``Δt`` after the previous keyframe undershoots: it
moves from the previous keyframe's value by the fraction ``r = 1 - (1 - min(1, Δt/T))²`` of
the way to its target, ``T = full_reach_s`` (the time a full movement takes).  Held targets
are always reached.  So faster speech gives graded undershoot of vowels, never a lost closure.

Consecutive keyframes are joined by Parke's cosine acceleration/deceleration,

    x(t) = x0 + (x1 - x0) * (1 - cos(pi * s)) / 2,   s = (t - t0) / (t1 - t0),

so every channel is C1-continuous (zero velocity at each keyframe) and stays inside the range
of its keyframe values.

References: Waters K. (1987) A muscle model for animating three-dimensional facial
expression, SIGGRAPH (the previous/current/next parser); Parke F. I. (1982) Parameterized
models for facial animation, IEEE CG&A (cosine interpolation).
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np

from coarticulation.context import Plan
from visemes.datafiles import DataTable, load_table
from visemes.inventory import load_inventory

PARAMS = (
    "weak_threshold",
    "hold_threshold",
    "silence_anticipation_s",
    "full_reach_s",
    "table",
)


def cosine_ease(t: np.ndarray, key_t: np.ndarray, key_v: np.ndarray) -> np.ndarray:
    """Cosine-eased interpolation through keyframes.

    Parameters
    ----------
    t : (N,) float64 seconds, the sample times.
    key_t : (K,) float64 seconds, strictly increasing keyframe times.
    key_v : (K,) float64 keyframe values.

    Returns
    -------
    (N,) float64; the first/last keyframe value is held before/after the keyframes.
    """
    t = np.asarray(t, dtype=np.float64)
    if len(key_t) == 1:
        return np.full_like(t, key_v[0])
    i = np.clip(np.searchsorted(key_t, t, side="right") - 1, 0, len(key_t) - 2)
    t0, t1 = key_t[i], key_t[i + 1]
    s = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
    return key_v[i] + (key_v[i + 1] - key_v[i]) * (1.0 - np.cos(np.pi * s)) / 2.0


def reach(dt: float, full_reach_s: float) -> float:
    """Fraction of a movement completed in ``dt`` seconds: 1 - (1 - min(1, dt/T))^2."""
    if full_reach_s <= 0.0:
        return 1.0
    x = min(1.0, max(0.0, dt / full_reach_s))
    return 1.0 - (1.0 - x) ** 2


def keyframes(plan: Plan, channel: str, p: dict) -> list[tuple[float, float, float, bool]]:
    """(time, value, dominance, held) keyframes of one channel, undershoot applied."""
    inventory = load_inventory()
    keys: list[tuple[float, float, float, bool]] = []
    last = len(plan.shapes) - 1
    for i, shape in enumerate(plan.shapes):
        seg = shape.segment
        value, dom = shape.values[channel], shape.dominance[channel]
        if shape.is_silence:
            # Neutral held through the silence, released shortly before speech begins.
            a = p["silence_anticipation_s"]
            lo = seg.start + (a if i > 0 else 0.0)
            hi = seg.end - (a if i < last else 0.0)
            if hi <= lo:
                lo = hi = seg.midpoint
            keys += (
                [(lo, value, 1.0, True), (hi, value, 1.0, True)]
                if hi > lo
                else [(lo, value, 1.0, True)]
            )
            continue
        if dom < p["weak_threshold"]:
            continue
        if not inventory[seg.symbol].is_vowel and dom >= p["hold_threshold"]:
            keys += [(seg.start, value, dom, True), (seg.end, value, dom, True)]
        else:
            keys.append((seg.midpoint, value, dom, False))
    # Two keyframes at the same instant (a held closure ending where the next begins):
    # keep the more dominant one.
    if not keys:  # every segment weak and no silence: fall back to each segment's midpoint
        keys = [(s.segment.midpoint, s.values[channel], 0.0, False) for s in plan.shapes]
    keys.sort(key=lambda k: (k[0], -k[2]))
    out: list[tuple[float, float, float, bool]] = []
    for k in keys:
        if out and abs(k[0] - out[-1][0]) < 1e-9:
            continue
        if out and not k[3]:
            t0, v0 = out[-1][0], out[-1][1]
            k = (k[0], v0 + reach(k[0] - t0, p["full_reach_s"]) * (k[1] - v0), k[2], False)
        out.append(k)
    return out


def load_params(params: dict) -> dict:
    """The method's parameters: its TOML table's values, overridden by ``params``."""
    table = load_table("coarticulation", params.pop("table", "waters-parke"))
    names = ("weak_threshold", "hold_threshold", "silence_anticipation_s", "full_reach_s")
    given = DataTable(params, "waters-parke parameters")
    p = {
        name: given.number(params, name, "", lo=0.0, hi=1.0)
        if name in params
        else table.number(table.data, name, "", lo=0.0, hi=1.0)
        for name in names
    }
    p["table"] = table.origin
    return p


def blend(plan: Plan, times: np.ndarray, fps: Fraction, **params) -> tuple[np.ndarray, dict]:
    """Channel values at ``times`` for the parser's ``plan``.

    Returns ``(values, used)``: ``values`` is ``(len(times), n_channels)`` float64 in the
    plan's channel order; ``used`` holds every parameter value applied.
    """
    p = load_params(dict(params))
    names = plan.channel_names
    values = np.empty((len(times), len(names)))
    for j, name in enumerate(names):
        keys = keyframes(plan, name, p)
        key_t = np.array([k[0] for k in keys])
        key_v = np.array([k[1] for k in keys])
        values[:, j] = cosine_ease(times, key_t, key_v)
    return values, p
