"""The muscle package's one exception type and the checks every constructor shares.

Every check raises :class:`MuscleError` with a one-line message of the form
``"<owner>: <parameter> = <value>; allowed: <range>"`` so that a researcher who mistyped a
rig constant sees which constant, what they gave, and what would have been accepted.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from visemes.errors import LipstimError

__all__ = [
    "MuscleError",
    "check_activation",
    "check_choice",
    "check_indices",
    "check_points",
    "check_real",
    "check_vector",
]


class MuscleError(LipstimError, ValueError):
    """A muscle, jaw, lid or model constant (or a per-frame input) is out of range: a
    :class:`~visemes.errors.LipstimError` (one line, no traceback), and a ``ValueError``."""


def _fmt(value: object) -> str:
    if isinstance(value, np.ndarray):
        return np.array2string(value, precision=6, threshold=8, max_line_width=10_000)
    return repr(value)


def check_real(
    owner: str,
    name: str,
    value: object,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
) -> float:
    """Return ``value`` as a finite float inside the given interval, or raise MuscleError.

    ``lo``/``hi`` of ``None`` mean unbounded on that side; ``*_open`` makes that end exclusive.
    """
    left = "(" if lo_open or lo is None else "["
    right = ")" if hi_open or hi is None else "]"
    lo_txt = "-inf" if lo is None else f"{lo:g}"
    hi_txt = "inf" if hi is None else f"{hi:g}"
    allowed = f"a finite real number in {left}{lo_txt}, {hi_txt}{right}"
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise MuscleError(f"{owner}: {name} = {_fmt(value)}; allowed: {allowed}") from None
    bad = not math.isfinite(x)
    if lo is not None:
        bad = bad or (x <= lo if lo_open else x < lo)
    if hi is not None:
        bad = bad or (x >= hi if hi_open else x > hi)
    if bad:
        raise MuscleError(f"{owner}: {name} = {_fmt(value)}; allowed: {allowed}")
    return x


def check_activation(owner: str, name: str, value: object) -> float:
    """An activation: finite, in [-1, 1] (negative pushes instead of pulls)."""
    return check_real(owner, name, value, lo=-1.0, hi=1.0)


def check_vector(owner: str, name: str, value: object, *, nonzero: bool = False) -> np.ndarray:
    """Return ``value`` as a finite float64 array of shape (3,), or raise MuscleError."""
    try:
        v = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise MuscleError(
            f"{owner}: {name} = {_fmt(value)}; allowed: 3 finite numbers (x, y, z) in mm"
        ) from None
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise MuscleError(
            f"{owner}: {name} = {_fmt(value)}; allowed: 3 finite numbers (x, y, z) in mm"
        )
    if nonzero and not np.linalg.norm(v) > 0.0:
        raise MuscleError(f"{owner}: {name} = {_fmt(value)}; allowed: a non-zero 3-vector")
    return v.copy()


def check_points(owner: str, name: str, value: object, *, n: int | None = None) -> np.ndarray:
    """Return ``value`` as a finite float64 array of shape (N, 3) (a copy is not guaranteed)."""
    want = "(N, 3)" if n is None else f"({n}, 3)"
    try:
        p = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise MuscleError(
            f"{owner}: {name} could not be read as numbers; allowed: a finite array of shape {want}"
        ) from None
    if p.ndim != 2 or p.shape[1] != 3 or (n is not None and p.shape[0] != n):
        raise MuscleError(
            f"{owner}: {name} has shape {p.shape}; allowed: a finite array of shape {want}"
        )
    if not np.all(np.isfinite(p)):
        raise MuscleError(
            f"{owner}: {name} contains NaN or inf; allowed: a finite array of shape {want}"
        )
    return p


def check_indices(owner: str, name: str, value: object, n: int | None = None) -> np.ndarray:
    """Return ``value`` as a 1-D int64 array of node indices in [0, n) (``n=None``: any index
    >= 0, for objects built before the mesh size is known), or raise MuscleError."""
    span = ">= 0" if n is None else f"in [0, {n - 1}]"
    allowed = f"a 1-D array of integer node indices {span}"
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError):
        raise MuscleError(f"{owner}: {name} = {_fmt(value)}; allowed: {allowed}") from None
    if raw.ndim != 1 or (raw.size and not np.issubdtype(raw.dtype, np.integer)):
        raise MuscleError(f"{owner}: {name} = {_fmt(raw)}; allowed: {allowed}")
    idx = raw.astype(np.int64)
    if idx.size and (idx.min() < 0 or (n is not None and idx.max() >= n)):
        raise MuscleError(f"{owner}: {name} = {_fmt(idx)}; allowed: {allowed}")
    return idx


def check_choice(owner: str, name: str, value: object, valid: Iterable[str]) -> str:
    """Return ``value`` if it is one of ``valid`` names, else raise MuscleError listing them."""
    names = tuple(valid)
    if not isinstance(value, str) or value not in names:
        raise MuscleError(
            f"{owner}: {name} = {_fmt(value)}; allowed: one of {', '.join(map(repr, names))}"
        )
    return value
