"""The ``"cohen-massaro-1993"`` blending method: dominance functions.

Every segment s exerts, on every channel, a dominance that falls off with the time τ from
the segment's centre,

    D_s(τ) = α_s · exp(−θ_s · |τ|^c),     θ_s = θ_anticipatory for τ < 0 (before the centre),
                                           θ_s = θ_carryover    for τ ≥ 0 (after it),

and a channel's value is the dominance-weighted mean of the segments' targets,

    F(t) = Σ_s D_s(t − centre_s) · T_s / Σ_s D_s(t − centre_s).

The targets T_s and the table dominances d_s come from the context parser
(:mod:`coarticulation.context`), so both blending methods start from the same mouth shapes.
The magnitude is the odds α_s = d_s / (1 − d_s), capped at the group's ``alpha_max`` (so
d = 1, "always reaches its own target", gets the cap and d = 0 has no influence), and
α = ``silence_alpha`` for silence.  θ (s^-c) is given per channel group and per class of
segment (vowel, consonant, silence) in ``coarticulation/data/cohen-massaro-1993.toml``.

Undershoot at fast rates is built in: segment centres come closer, the neighbours'
dominances overlap more and no target is fully reached.  With c > 1 every D_s has zero slope
at its centre, so F is C1-continuous; c = 1 leaves a corner (a jump in slope) at every
segment centre.  F is a convex combination of targets, so it stays inside their range.

Reference: Cohen M. M., Massaro D. W. (1993) Modeling coarticulation in synthetic visual
speech.  In Thalmann N. M., Thalmann D. (eds) Models and Techniques in Computer Animation,
Springer, 139-156.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np

from coarticulation.context import Plan
from visemes.datafiles import DataTable, load_table
from visemes.inventory import load_inventory

PARAMS = ("c", "silence_alpha", "table")
CHUNK_ELEMENTS = 1 << 20  # segments x times evaluated at once
CLASSES = ("vowel", "consonant", "silence")
SIDES = ("anticipatory", "carryover")


def dominance(tau: np.ndarray, alpha: float, theta_before: float, theta_after: float, c: float):
    """D(τ) = α · exp(−θ · |τ|^c), θ = ``theta_before`` for τ < 0, else ``theta_after``."""
    tau = np.asarray(tau, dtype=np.float64)
    theta = np.where(tau < 0.0, theta_before, theta_after)
    return alpha * np.exp(-theta * np.abs(tau) ** c)


def alpha_of(d: np.ndarray, alpha_max: float) -> np.ndarray:
    """Magnitude from the table's dominance: the odds d / (1 - d), capped at ``alpha_max``
    (d = 1 "always reaches its own target" gets the cap; d = 0 has no influence)."""
    d = np.asarray(d, dtype=np.float64)
    with np.errstate(divide="ignore"):
        odds = np.where(d < 1.0, d / np.maximum(1.0 - d, 1e-300), np.inf)
    return np.clip(odds, 1e-12, alpha_max)


def _group(table: DataTable, g: str, spec, base: dict | None) -> dict:
    where = f"group.{g}"
    if not isinstance(spec, dict):
        raise table.error(where, f"must be a table with alpha_max and {', '.join(CLASSES)}")
    bad = sorted(set(spec) - {"alpha_max", *CLASSES})
    if bad:
        raise table.error(
            f"{where}.{bad[0]}", f"unknown key; valid: alpha_max, {', '.join(CLASSES)}"
        )
    out = {
        "alpha_max": table.number(
            spec, "alpha_max", where, lo=1.0, hi=1e9, default=base and base["alpha_max"]
        )
    }
    for cls in CLASSES:
        sub = spec.get(cls, {})
        if not isinstance(sub, dict) or sorted(set(sub) - set(SIDES)):
            raise table.error(f"{where}.{cls}", f"must be {{ {' = .., '.join(SIDES)} = .. }}")
        for side in SIDES:
            default = base[cls][side] if base else None
            out.setdefault(cls, {})[side] = table.number(
                sub, side, f"{where}.{cls}", lo=0.0, hi=1e9, default=default
            )
    return out


def load_params(params: dict, groups) -> dict:
    """Parameters from the TOML table, with keyword overrides for ``c`` and ``silence_alpha``.

    Returns a dict with ``c``, ``silence_alpha``, ``table`` and ``groups``: group ->
    {alpha_max, vowel/consonant/silence: {anticipatory, carryover}} for every channel group
    of the plan (a group, or a key, the table does not give takes ``[group.default]``'s).
    """
    table = load_table("coarticulation", params.pop("table", "cohen-massaro-1993"))
    given = DataTable(params, "cohen-massaro-1993 parameters")

    def number(name: str, lo: float, hi: float) -> float:
        if name in params:
            return given.number(params, name, "", lo=lo, hi=hi)
        return table.number(table.data, name, "", lo=lo, hi=hi)

    p = {"c": number("c", 1.0, 8.0), "silence_alpha": number("silence_alpha", 1e-9, 1e9)}
    section = table.section("group")
    unknown = sorted(set(section) - {"default", *groups})
    if unknown:
        raise table.error(
            f"group.{unknown[0]}", f"not a channel group; valid: default, {', '.join(groups)}"
        )
    if "default" not in section:
        raise table.error("group.default", "missing; every group falls back to it")
    base = _group(table, "default", section["default"], None)
    p["groups"] = {"default": base}
    for g in groups:
        p["groups"][g] = _group(table, g, section.get(g, {}), base)
    p["table"] = table.origin
    return p


def blend(plan: Plan, times: np.ndarray, fps: Fraction, **params) -> tuple[np.ndarray, dict]:
    """Channel values at ``times`` for the parser's ``plan``.

    Returns ``(values, used)``: ``values`` is ``(len(times), n_channels)`` float64 in the
    plan's channel order; ``used`` holds every parameter value applied.
    """
    p = load_params(dict(params), tuple(plan.groups))
    inventory = load_inventory()
    times = np.asarray(times, dtype=np.float64)
    classes = [
        "silence"
        if s.is_silence
        else ("vowel" if inventory[s.segment.symbol].is_vowel else "consonant")
        for s in plan.shapes
    ]
    names = plan.channel_names
    values = np.empty((len(times), len(names)))
    # Every segment contributes at every instant (exactly as published); the times are taken
    # in chunks so memory stays bounded for long utterances.
    step = max(1, CHUNK_ELEMENTS // max(1, len(plan.shapes)))
    for lo in range(0, len(times), step):
        values[lo : lo + step] = _blend_chunk(plan, classes, times[lo : lo + step], p)
    return values, p


def _blend_chunk(plan: Plan, classes: list[str], times: np.ndarray, p: dict) -> np.ndarray:
    centres = np.array([s.segment.midpoint for s in plan.shapes])
    tau = times[None, :] - centres[:, None]  # (segments, times)
    before = tau < 0.0
    power = np.abs(tau) ** p["c"]
    silence = np.array([k == "silence" for k in classes])
    names = plan.channel_names
    values = np.empty((len(times), len(names)))
    for j, name in enumerate(names):
        g = p["groups"][plan.group_of(name)]
        d = np.array([s.dominance[name] for s in plan.shapes])
        alpha = np.where(silence, p["silence_alpha"], alpha_of(d, g["alpha_max"]))
        ant = np.array([g[k]["anticipatory"] for k in classes])[:, None]
        car = np.array([g[k]["carryover"] for k in classes])[:, None]
        theta = np.where(before, ant, car)
        log_d = np.log(alpha)[:, None] - theta * power
        # Normalise by the largest term at each instant: Σ D·T / Σ D is unchanged and nothing
        # underflows far from every centre (a long pause).
        w = np.exp(log_d - log_d.max(axis=0, keepdims=True))
        target = np.array([s.values[name] for s in plan.shapes])
        values[:, j] = (w * target[:, None]).sum(axis=0) / w.sum(axis=0)
    return values
