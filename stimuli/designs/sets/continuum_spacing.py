"""Where the steps of a continuum axis lie: evenly in the parameter, or evenly in a measured
articulatory metric.

An axis is a position ``p`` in [0, 1] (alpha for a consonant axis, (value - LO) / (HI - LO) for
a sweep).  The spacings, by name (:func:`spacings`):

* ``linear``: ``p_k = k / (n - 1)``;
* ``aperture``, ``width``, ``protrusion``, ``jaw``: equal steps of the lip aperture, lip
  width, lip protrusion (mm) or jaw angle (degrees) that the face *shows* at the consonant
  release (:mod:`stimuli.face.measures`, read off the posed mesh).  The metric is measured
  at 101 evenly spaced positions; it must change strictly monotonically over them (else an
  error: there is no single position for a given value) and differ between the endpoints by
  at least 0.01 (mm or degrees).  The targets ``m_0 + k / (n - 1) * (m_1 - m_0)`` are then
  found by bisection between the bracketing grid positions, to 1e-10 in p, so the measured
  values are evenly spaced to float precision.

This equal-metric spacing is lipstim's reading of "equal physical steps" continua (steps
equal in a measured articulatory quantity rather than in the synthesis parameter); which
quantity matters perceptually is the researcher's choice.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from visemes.errors import LipstimError

GRID = 101
MIN_RANGE = 0.01
TOLERANCE = 1e-10

PoseAt = Callable[[float], Mapping[str, float]]


class Metric(NamedTuple):
    """A measure of the posed face: ``measure(face, posed) -> float`` in ``unit``; ``key``
    names it in sidecars (``lip_aperture_mm``)."""

    measure: Callable
    unit: str
    description: str
    key: str


def metrics() -> dict[str, Metric]:
    """Metric name -> :class:`Metric`."""
    from stimuli.face import measures as m

    return {
        "aperture": Metric(
            m.lip_aperture_mm,
            "mm",
            "lip aperture (inner-lip gap at the midline)",
            "lip_aperture_mm",
        ),
        "width": Metric(m.lip_width_mm, "mm", "lip width (corner to corner)", "lip_width_mm"),
        "protrusion": Metric(
            m.lip_protrusion_mm,
            "mm",
            "lip protrusion (forward lip displacement)",
            "lip_protrusion_mm",
        ),  # fmt: skip
        "jaw": Metric(m.jaw_deg, "deg", "jaw angle (rotation of the lower teeth)", "jaw_deg"),
    }


@dataclass(frozen=True)
class Spacing:
    """The positions of an axis's steps and, for a metric spacing, the measured values.

    Attributes
    ----------
    name : the spacing (``linear``, ``aperture`` ...).
    positions : tuple of float in [0, 1], the first exactly 0 and the last exactly 1.
    metric, unit : the metric measured (None for linear) and its unit (mm, deg).
    values : the metric at each position (None for linear).
    """

    name: str
    positions: tuple[float, ...]
    metric: str | None = None
    unit: str | None = None
    values: tuple[float, ...] | None = None

    def record(self) -> dict:
        out = {"spacing": self.name, "positions": list(self.positions)}
        if self.metric is not None:
            out["metric"] = {
                "name": self.metric,
                "unit": self.unit,
                "measured_at": "the consonant release (the end of the consonant segment)",
                "values": list(self.values),
                "grid": GRID,
                "tolerance": TOLERANCE,
            }
        return out


def linear(n: int, pose_at: PoseAt | None = None, face=None) -> Spacing:
    """``n`` positions ``k / (n - 1)``."""
    return Spacing("linear", tuple(k / (n - 1) for k in range(n)))


def _equal(metric: str) -> Callable[[int, PoseAt, object], Spacing]:
    def space(n: int, pose_at: PoseAt, face) -> Spacing:
        func, unit, what, _ = metrics()[metric]

        def m(p: float) -> float:
            return float(func(face, face.pose(pose_at(p))))

        grid = np.linspace(0.0, 1.0, GRID)
        values = np.array([m(p) for p in grid])
        span = values[-1] - values[0]
        if abs(span) < MIN_RANGE:
            raise LipstimError(
                f"--spacing {metric}: the {what} at the release is {values[0]:.3f} {unit} at "
                "both endpoints; choose another metric or --spacing linear"
            )
        steps = np.diff(values) * np.sign(span)
        if np.any(steps <= 0):
            i = int(np.flatnonzero(steps <= 0)[0])
            raise LipstimError(
                f"--spacing {metric}: the {what} at the release is not strictly monotone "
                f"between the endpoints ({values[i]:.4f} {unit} at position {grid[i]:.2f}, {values[i + 1]:.4f} at "
                f"{grid[i + 1]:.2f}); choose another metric or --spacing linear"
            )
        positions = [0.0]
        for k in range(1, n - 1):
            target = values[0] + k / (n - 1) * span
            i = int(np.searchsorted(values * np.sign(span), target * np.sign(span)))
            lo, hi = grid[i - 1], grid[i]
            while hi - lo > TOLERANCE:
                mid = 0.5 * (lo + hi)
                if (m(mid) - target) * np.sign(span) < 0:
                    lo = mid
                else:
                    hi = mid
            positions.append(float(0.5 * (lo + hi)))
        positions.append(1.0)
        return Spacing(metric, tuple(positions), metric, unit, tuple(m(p) for p in positions))

    return space


def spacings() -> dict[str, Callable[[int, PoseAt, object], Spacing]]:
    """Spacing name -> ``space(n, pose_at, face) -> Spacing``."""
    return {"linear": linear, **{name: _equal(name) for name in metrics()}}


def space(name: str, n: int, pose_at: PoseAt, face) -> Spacing:
    """The ``n`` positions of an axis under spacing ``name``; ``pose_at(p)`` gives the track
    values (channel -> value) at the consonant release at position p, ``face`` is posed
    with them.  An unknown name is an error listing the valid ones."""
    registry = spacings()
    if name not in registry:
        raise LipstimError(f"unknown --spacing '{name}'; valid: {', '.join(registry)}")
    if n < 2:
        raise LipstimError(f"a continuum axis needs at least 2 steps (its endpoints), got {n}")
    return registry[name](n, pose_at, face)
