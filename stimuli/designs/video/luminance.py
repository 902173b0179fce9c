"""Luminance equalisation: every stimulus of a set brought to one target mean luminance.

A stimulus's luminance is the mean, over its frames, of each frame's mean relative luminance
(BT.709 weights, linear light clipped to [0, 1]; measured on the GPU as it renders).  It is
changed with the exposure, a linear gain on the whole image, background included, the way a
camera's exposure would.  Without clipping, luminance is proportional to exposure and one
measurement suffices; where highlights clip it grows more slowly, so the exposure is found by
repeated proportional steps (a secant iteration through the origin) until the measured mean is
within ``tolerance`` of the target.  Equalising each stimulus of a set to the same target
equalises the set; ``Settings.luminance_target`` does it per stimulus and records it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from stimuli.encode.colour import equalising_exposures
from visemes.errors import LipstimError


@dataclass
class Equalisation:
    """The outcome: the exposure found, the luminance it gives, and every step taken."""

    target: float
    exposure: float
    luminance: float
    steps: list[tuple[float, float]] = field(default_factory=list)  # (exposure, luminance)

    def as_dict(self) -> dict:
        return {
            "target": self.target,
            "exposure": round(self.exposure, 9),
            "achieved": round(self.luminance, 6),
            "steps": [{"exposure": round(e, 9), "luminance": round(y, 6)} for e, y in self.steps],
            "definition": "mean over frames of each frame's mean relative luminance",
        }


def solve_exposure(
    measure: Callable[[float], float],
    target: float,
    start: float = 1.0,
    tolerance: float = 1e-3,
    max_steps: int = 6,
) -> Equalisation:
    """The exposure at which ``measure(exposure)`` is within ``tolerance`` (relative) of
    ``target``.  Raises LipstimError if it cannot be reached (e.g. a target above what the
    scene gives when everything clips)."""
    exposure = float(start)
    steps = []
    for _ in range(max_steps):
        y = float(measure(exposure))
        steps.append((exposure, y))
        if abs(y - target) <= tolerance * target:
            return Equalisation(target, exposure, y, steps)
        exposure = equalising_exposures({"s": y}, target, {"s": exposure})["s"]
    raise LipstimError(
        f"luminance target {target} not reached in {max_steps} steps (last {steps[-1][1]:.4f} "
        f"at exposure {steps[-1][0]:.4f}); most of the image clips: choose a lower target"
    )
