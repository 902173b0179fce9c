"""Facial expressions: FACS action units and the six basic emotions, as data.

``stimuli/face/data/expressions.toml`` maps each action unit (Ekman & Friesen 1978) to
standard-named channels and each emotion to action-unit intensities, so the same
expressions drive any rigged face.  :func:`expression_values` turns an emotion (or one action
unit) into channel values for a face; :func:`combine` adds an expression to speech: muscle
activations and fractions add and are clamped to 0..1, the jaw angles add.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from visemes.datafiles import DataTable, load_table
from visemes.errors import LipstimError

EMOTIONS = ("happiness", "sadness", "surprise", "fear", "anger", "disgust")


def load_expressions(name_or_path: str | Path = "expressions") -> DataTable:
    table = load_table("stimuli.face", name_or_path)
    for key in ("action_units", "expressions"):
        table.section(key)
    return table


def names(table: DataTable | None = None) -> list[str]:
    """The expressions of a table (the six emotions first)."""
    table = table or load_expressions()
    return list(table.section("expressions"))


def parse_expression(text: str, table: DataTable | None = None) -> tuple[str, float]:
    """``"NAME[:WEIGHT]"`` -> ``(name, weight)``: an emotion or action unit of ``table`` and
    its intensity, 0..1 (default 1); anything else is a one-line LipstimError."""
    name, sep, weight = str(text).partition(":")
    table = table or load_expressions()
    valid = [*table.section("expressions"), *table.section("action_units")]
    if name not in valid:
        raise LipstimError(f"unknown expression '{name}'; valid: {', '.join(valid)}, as NAME or "
                           "NAME:WEIGHT (e.g. happiness:0.5)")  # fmt: skip
    try:
        w = float(weight) if sep else 1.0
    except ValueError:
        w = float("nan")
    if not 0.0 <= w <= 1.0:
        raise LipstimError(f"expression '{text}': the weight must be a number 0..1, e.g. "
                           f"{name}:0.5")  # fmt: skip
    return name, w


def _expand(channel: str, channels: tuple[str, ...] | None) -> list[str]:
    if channels is None or channel in channels:
        return [channel]
    sides = [f"{channel}_l", f"{channel}_r"]
    if all(s in channels for s in sides):
        return sides
    raise LipstimError(
        f"expression channel '{channel}' is not a channel of this face (nor its _l/_r)"
    )


def expression_values(
    name: str,
    channels: tuple[str, ...] | None = None,
    intensity: float = 1.0,
    table: DataTable | None = None,
) -> dict[str, float]:
    """Channel values of expression (or action unit) ``name`` at ``intensity`` (0..1).

    ``channels``: the face's channels (``Face.channels``), to expand bilateral names; without
    it, names are returned as written.
    """
    table = table or load_expressions()
    aus, exprs = table.section("action_units"), table.section("expressions")
    if not 0.0 <= intensity <= 1.0:
        raise LipstimError(f"expression intensity {intensity!r}; allowed: 0 to 1")
    if name in exprs:
        weights = exprs[name].get("action_units", {})
        where = f"expressions.{name}.action_units"
    elif name in aus:
        weights, where = {name: 1.0}, "action_units"
    else:
        raise LipstimError(
            f"unknown expression '{name}'; valid: {', '.join(exprs)} or an action unit ({', '.join(aus)})"
        )
    out: dict[str, float] = {}
    for au, w in weights.items():
        if au not in aus:
            raise table.error(f"{where}.{au}", f"unknown action unit; valid: {', '.join(aus)}")
        w = table.number(weights, au, where, lo=0.0, hi=1.0)
        spec = aus[au].get("channels", {})
        for ch in spec:
            v = table.number(spec, ch, f"action_units.{au}.channels")
            for c in _expand(ch, channels):
                out[c] = out.get(c, 0.0) + intensity * w * v
    return combine(out)


def clamp_sum(channel: str, value):
    """A summed value of ``channel`` (a float or an array): the jaw angle as it is, every
    other channel clamped to 0..1."""
    return value if channel == "jaw_deg" else np.clip(value, 0.0, 1.0)


def combine(*layers: Mapping[str, float]) -> dict[str, float]:
    """Sum channel values; everything but ``jaw_deg`` is clamped to 0..1 (:func:`clamp_sum`)."""
    out: dict[str, float] = {}
    for layer in layers:
        for k, v in layer.items():
            out[k] = out.get(k, 0.0) + float(v)
    return {k: float(clamp_sum(k, v)) for k, v in out.items()}
