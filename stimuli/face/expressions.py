"""Facial expressions: FACS action units and the six basic emotions, as data.

``stimuli/face/data/expressions.toml`` maps each action unit (Ekman & Friesen 1978) to
standard-named channels and each emotion to action-unit intensities, so the same
expressions drive any rigged face.  :func:`expression_values` turns an emotion (or one action
unit) into channel values for a face; :func:`combine` adds an expression to speech: muscle
activations and fractions add and are clamped to 0..1, the jaw angles add.

:func:`parse_expression` reads the command line's and design files' spelling: layers
``NAME[:WEIGHT]`` held over the whole video, or ``NAME[:WEIGHT]@START-END[~RAMP]`` timed
(seconds on the video's clock), joined by ``+``; :func:`expression_track` makes their values
frame by frame.  The onset-apex-offset shape of a timed layer (raised-cosine ramps inside the
interval) is lipstim's choice, not taken from a published model.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import numpy as np

from visemes.datafiles import DataTable, load_table
from visemes.errors import LipstimError

EMOTIONS = ("happiness", "sadness", "surprise", "fear", "anger", "disgust")


def load_expressions(name_or_path: str | Path = "expressions") -> DataTable:
    table = load_table("stimuli.face", name_or_path)
    for key in ("action_units", "expressions", "timing"):
        table.section(key)
    return table


def names(table: DataTable | None = None) -> list[str]:
    """The expressions of a table (the six emotions first)."""
    table = table or load_expressions()
    return list(table.section("expressions"))


SYNTAX = "NAME[:WEIGHT][@START-END[~RAMP]], layers joined by '+'"


@dataclass(frozen=True)
class Layer:
    """One expression layer: emotion or action unit ``name`` at ``weight`` (0..1), held over
    the whole video (``start`` None) or from ``start`` to ``end`` (s, on the video's clock:
    frame n is at n / fps, lead-in included, the times of the stimulus's TextGrid), rising
    and falling with raised-cosine ramps of ``ramp`` s (None: the table's ``timing.ramp_s``)
    inside that interval."""

    name: str
    weight: float = 1.0
    start: float | None = None
    end: float | None = None
    ramp: float | None = None

    def text(self) -> str:
        """The canonical spelling (``happiness:0.5``, ``AU12:1@0.2-1.1~0.1``)."""
        out = f"{self.name}:{self.weight:g}"
        if self.start is not None:
            out += f"@{self.start:g}-{self.end:g}"
            if self.ramp is not None:
                out += f"~{self.ramp:g}"
        return out

    def envelope(self, n_frames: int, fps: Fraction, ramp: float) -> np.ndarray:
        """The layer's weight 0..1 on each of ``n_frames`` frames at ``fps``: (n_frames,)
        float64, all ones for a held layer."""
        if self.start is None:
            return np.ones(n_frames)
        r = ramp if self.ramp is None else self.ramp
        t = np.arange(n_frames) / float(fps)
        on = np.clip((t - self.start) / r, 0.0, 1.0) if r > 0 else (t >= self.start) * 1.0
        off = np.clip((self.end - t) / r, 0.0, 1.0) if r > 0 else (t <= self.end) * 1.0
        inside = (t >= self.start) & (t <= self.end)
        return np.where(inside, (0.5 - 0.5 * np.cos(np.pi * np.minimum(on, off))), 0.0)


@dataclass(frozen=True)
class Expression:
    """An expression as layers added together (``"happiness:0.4+AU1@0.8-1.3"``)."""

    layers: tuple[Layer, ...]

    def text(self) -> str:
        return "+".join(layer.text() for layer in self.layers)

    def label(self) -> str:
        """A file-name token: ``happiness-0.5``, ``AU12-1_at0.2-1.1``."""
        out = self.text().replace(":", "-").replace("@", "_at").replace("~", "_ramp")
        return out.replace("+", "_and_")


def _seconds(value: str, what: str, text: str) -> float:
    try:
        v = float(value)
    except ValueError:
        v = float("nan")
    if not (math.isfinite(v) and 0.0 <= v <= 3600.0):
        raise LipstimError(f"expression '{text}': the {what} must be a time in seconds, 0 to "
                           f"3600, as {SYNTAX} (e.g. happiness:0.5@0.2-1.4)")  # fmt: skip
    return v


def _layer(text: str, valid: list[str], whole: str) -> Layer:
    head, at, timing = text.partition("@")
    name, sep, weight = head.partition(":")
    if name not in valid:
        raise LipstimError(f"unknown expression '{name}'; valid: {', '.join(valid)}, as "
                           f"{SYNTAX} (e.g. happiness:0.5)")  # fmt: skip
    try:
        w = float(weight) if sep else 1.0
    except ValueError:
        w = float("nan")
    if not 0.0 <= w <= 1.0:
        raise LipstimError(f"expression '{whole}': the weight must be a number 0..1, e.g. "
                           f"{name}:0.5")  # fmt: skip
    if not at:
        return Layer(name, w)
    span, tilde, ramp = timing.partition("~")
    start, dash, end = span.partition("-")
    if not dash:
        raise LipstimError(f"expression '{whole}': give the time as @START-END in seconds, "
                           f"e.g. {name}@0.2-1.4")  # fmt: skip
    t0, t1 = _seconds(start, "start", whole), _seconds(end, "end", whole)
    r = _seconds(ramp, "ramp", whole) if tilde else None
    if t1 <= t0:
        raise LipstimError(f"expression '{whole}': the end ({t1:g} s) must come after the "
                           f"start ({t0:g} s)")  # fmt: skip
    if r is not None and 2 * r > t1 - t0 + 1e-12:
        raise LipstimError(f"expression '{whole}': the ramps (~{r:g} s each) are longer than "
                           f"half the interval ({t1 - t0:g} s); shorten them")  # fmt: skip
    return Layer(name, w, t0, t1, r)


def parse_expression(text: str, table: DataTable | None = None) -> Expression:
    """``"NAME[:WEIGHT][@START-END[~RAMP]]"``, layers joined by ``+`` -> :class:`Expression`:
    each an emotion or action unit of ``table`` at an intensity 0..1 (default 1), held or
    timed (s); anything else is a one-line LipstimError."""
    table = table or load_expressions()
    valid = [*table.section("expressions"), *table.section("action_units")]
    parts = str(text).split("+")
    if len(parts) > 16:
        raise LipstimError(f"expression '{text}': at most 16 layers")
    return Expression(tuple(_layer(part, valid, str(text)) for part in parts))


def default_ramp(table: DataTable | None = None) -> float:
    """The table's ramp (s) for a timed layer that gives none (``timing.ramp_s``)."""
    table = table or load_expressions()
    return table.number(table.section("timing"), "ramp_s", "timing", lo=0.0, hi=10.0)


def expression_track(
    expression: Expression, channels: tuple[str, ...], n_frames: int, fps: Fraction,
    table: DataTable | None = None,
) -> dict[str, np.ndarray]:  # fmt: skip
    """Each channel the expression sets, as its value on each of ``n_frames`` frames:
    (n_frames,) float64 arrays, the layers' values (:func:`expression_values`) times their
    envelopes, summed (not yet clamped: :func:`clamp_sum` does that with the speech).  A layer
    that ends after the video does is a one-line LipstimError."""
    table = table or load_expressions()
    ramp = default_ramp(table)
    duration = n_frames / float(fps)
    out: dict[str, np.ndarray] = {}
    for layer in expression.layers:
        if layer.end is not None and layer.end > duration + 1e-9:
            raise LipstimError(f"expression '{layer.text()}' ends at {layer.end:g} s, after "
                               f"the video ({duration:.3f} s, lead-out included); end it "
                               "earlier or add --lead-out-ms")  # fmt: skip
        r = ramp if layer.ramp is None else layer.ramp
        if layer.start is not None and 2 * r > layer.end - layer.start + 1e-12:
            raise LipstimError(f"expression '{layer.text()}': the ramps ({r:g} s each) are "
                               "longer than half its interval; give a shorter ~RAMP")  # fmt: skip
        env = layer.envelope(n_frames, fps, ramp)
        for c, v in expression_values(layer.name, channels, layer.weight, table).items():
            out[c] = out.get(c, np.zeros(n_frames)) + env * v
    return out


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
