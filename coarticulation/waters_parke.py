"""The ``"waters-parke"`` blending method: keyframed targets with cosine easing.

Each segment places keyframes for each channel group it dominates (a vowel at its midpoint;
a strongly specified consonant, such as a bilabial closure, at its start and end, so the
target is held through the closure); weakly specified segments place none and take their
neighbours' values.  Consecutive keyframes are joined by Parke's cosine
acceleration/deceleration,

    x(t) = x0 + (x1 - x0) * (1 - cos(pi * s)) / 2,   s = (t - t0) / (t1 - t0),

so every channel is C1-continuous (zero velocity at each keyframe) and stays inside the range
of its keyframe values.

References: Waters K. (1987) A muscle model for animating three-dimensional facial
expression, SIGGRAPH (the proposal of a previous/current/next phoneme parser); Parke F. I.
(1982) Parameterized models for facial animation, IEEE CG&A (cosine interpolation).
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np

from visemes.datafiles import load_table
from visemes.inventory import VOWEL_KINDS, load_inventory
from visemes.segments import SILENCE, Segment
from visemes.targets import TargetTable

PARAMS = ("weak_threshold", "hold_threshold", "silence_anticipation_s", "table")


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


def _keyframes(segments, targets, group, members, p) -> list[tuple[float, float, float]]:
    """(time, dominance, segment index) keyframes of one channel group."""
    inventory = load_inventory()
    keys: list[tuple[float, float, int]] = []
    last = len(segments) - 1
    for i, seg in enumerate(segments):
        dom = targets[seg.symbol].dominance[members[0]]
        if seg.symbol == SILENCE:
            # Neutral held through the silence, released shortly before speech begins.
            a = p["silence_anticipation_s"]
            lo = seg.start + (a if i > 0 else 0.0)
            hi = seg.end - (a if i < last else 0.0)
            if hi <= lo:
                lo = hi = seg.midpoint
            keys += [(lo, 1.0, i), (hi, 1.0, i)] if hi > lo else [(lo, 1.0, i)]
            continue
        if dom < p["weak_threshold"]:
            continue
        kind = inventory[seg.symbol].kind
        if kind not in VOWEL_KINDS and dom >= p["hold_threshold"]:
            keys += [(seg.start, dom, i), (seg.end, dom, i)]
        else:
            keys.append((seg.midpoint, dom, i))
    # Two keyframes at the same instant (a held closure ending where the next begins):
    # keep the more dominant one.
    keys.sort(key=lambda k: (k[0], -k[1]))
    out: list[tuple[float, float, int]] = []
    for k in keys:
        if out and abs(k[0] - out[-1][0]) < 1e-9:
            continue
        out.append(k)
    return out


def blend(
    segments: list[Segment],
    targets: TargetTable,
    times: np.ndarray,
    fps: Fraction,
    **params,
) -> tuple[np.ndarray, dict]:
    """Channel values at ``times`` for the timed ``segments``.

    Returns ``(values, used)``: ``values`` is ``(len(times), n_channels)`` float64 in the
    target table's channel order; ``used`` holds every parameter value applied.
    """
    table = load_table("coarticulation", params.pop("table", "waters-parke"))
    p = {
        "weak_threshold": table.number(table.data, "weak_threshold", "", lo=0.0, hi=1.0),
        "hold_threshold": table.number(table.data, "hold_threshold", "", lo=0.0, hi=1.0),
        "silence_anticipation_s": table.number(
            table.data, "silence_anticipation_s", "", lo=0.0, hi=1.0
        ),
    }
    p.update(params)
    names = targets.channel_names
    values = np.empty((len(times), len(names)))
    for group, members in targets.groups.items():
        keys = _keyframes(segments, targets, group, members, p)
        key_t = np.array([k[0] for k in keys])
        for name in members:
            key_v = np.array(
                [
                    targets.neutral()[name]
                    if segments[k[2]].symbol == SILENCE
                    else targets[segments[k[2]].symbol].values[name]
                    for k in keys
                ]
            )
            values[:, names.index(name)] = cosine_ease(times, key_t, key_v)
    p["table"] = table.origin
    return values, p
