"""Fall-off ramps: the shape that takes a muscle's influence from 1 down to 0.

Waters (1987) uses the quarter cosine ``cos(x * pi/2)`` for both the angular fall-off (x = mu/Omega)
and the radial fall-off (x = 1 - D/Rs inside Rs, x = (D - Rs)/(Rf - Rs) between Rs and Rf).
Here that shape is pluggable. A *ramp* is a vectorised function ``f(x)`` on ``x`` in [0, 1]
(float64 array, any shape, dimensionless) returning an array of the same shape with ``f(0) = 1``,
``f(1) = 0``, non-increasing in between and in [0, 1]. Callers clip ``x`` to [0, 1] first.

Built-in ramps (by name):

``"cosine"``      ``cos(x pi/2)``: the paper's; slope 0 at x = 0, slope -pi/2 at x = 1.
``"linear"``      ``1 - x``: a tent; kinks at both ends (the field is continuous, not smooth).
``"smoothstep"``  ``1 - x^2 (3 - 2x)``: slope 0 at both ends, so the field is C1 at the zone edge
                  and at Rf as well as at Rs.
``"gaussian"``    ``(exp(-x^2 / 2s^2) - exp(-1 / 2s^2)) / (1 - exp(-1 / 2s^2))`` with s = 0.4:
                  a bell shifted and rescaled so that it reaches exactly 0 at x = 1; more of the
                  pull is concentrated near x = 0 than with the cosine.

A user-supplied callable with the same contract is also accepted wherever a ramp name is; it is
checked once (by sampling) when the muscle is built.
"""

from __future__ import annotations

from collections.abc import Callable
from types import MappingProxyType

import numpy as np

from .errors import MuscleError

__all__ = ["RAMPS", "Ramp", "resolve_ramp"]

Ramp = Callable[[np.ndarray], np.ndarray]

_GAUSS_S = 0.4
_GAUSS_FLOOR = float(np.exp(-1.0 / (2.0 * _GAUSS_S**2)))


def cosine(x: np.ndarray) -> np.ndarray:
    """``cos(x pi/2)`` (Waters 1987)."""
    return np.cos(x * (np.pi / 2.0))


def linear(x: np.ndarray) -> np.ndarray:
    """``1 - x``."""
    return 1.0 - x


def smoothstep(x: np.ndarray) -> np.ndarray:
    """``1 - x^2 (3 - 2x)`` (Hermite smoothstep, reversed)."""
    return 1.0 - x * x * (3.0 - 2.0 * x)


def gaussian(x: np.ndarray) -> np.ndarray:
    """A Gaussian bell (sigma 0.4) shifted and scaled to reach exactly 0 at x = 1."""
    return (np.exp(-(x * x) / (2.0 * _GAUSS_S**2)) - _GAUSS_FLOOR) / (1.0 - _GAUSS_FLOOR)


#: Read-only registry of the built-in ramps, by name.
RAMPS: MappingProxyType[str, Ramp] = MappingProxyType(
    {"cosine": cosine, "linear": linear, "smoothstep": smoothstep, "gaussian": gaussian}
)


def resolve_ramp(owner: str, value: str | Ramp) -> tuple[str, Ramp]:
    """Return ``(name, ramp)`` for a registered name or a conforming callable.

    Raises MuscleError listing the valid names for an unknown name, and explaining the contract
    for a callable that does not satisfy it (f(0) = 1, f(1) = 0, values in [0, 1], non-increasing).
    """
    valid = ", ".join(map(repr, RAMPS))
    if isinstance(value, str):
        if value not in RAMPS:
            raise MuscleError(
                f"{owner}: interpolant = {value!r}; allowed: one of {valid} or a callable ramp"
            )
        return value, RAMPS[value]
    if not callable(value):
        raise MuscleError(
            f"{owner}: interpolant = {value!r}; allowed: one of {valid} or a callable ramp"
        )
    x = np.linspace(0.0, 1.0, 257)
    try:
        y = np.asarray(value(x), dtype=np.float64)
    except Exception as exc:  # the user's function failed: report it as a bad constant
        raise MuscleError(
            f"{owner}: interpolant {value!r} raised {type(exc).__name__} on x in [0, 1]; "
            "allowed: a vectorised f with f(0)=1, f(1)=0, values in [0, 1], non-increasing"
        ) from exc
    ok = (
        y.shape == x.shape
        and bool(np.all(np.isfinite(y)))
        and abs(y[0] - 1.0) <= 1e-9
        and abs(y[-1]) <= 1e-9
        and bool(np.all((y >= -1e-12) & (y <= 1.0 + 1e-12)))
        and bool(np.all(np.diff(y) <= 1e-12))
    )
    if not ok:
        raise MuscleError(
            f"{owner}: interpolant {value!r} is not a ramp; "
            "allowed: a vectorised f with f(0)=1, f(1)=0, values in [0, 1], non-increasing"
        )
    return getattr(value, "__name__", "custom"), value
