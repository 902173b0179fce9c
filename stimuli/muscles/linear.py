"""The linear (parallel) muscle: its constants, their checks, and dispatch to a method.

The equations live in :mod:`stimuli.muscles.waters1987` (the default, Waters 1987) and
:mod:`stimuli.muscles.parke_waters1996` (the book's SimpleFace variant).
"""

from __future__ import annotations

import math
from types import MappingProxyType, ModuleType

import numpy as np

from . import parke_waters1996, waters1987
from .errors import MuscleError, check_activation, check_choice, check_points, check_real
from .errors import check_vector as _vec
from .interpolants import Ramp, resolve_ramp

__all__ = ["METHODS", "LinearMuscle"]

#: Read-only registry of linear-muscle methods, by name.
METHODS: MappingProxyType[str, ModuleType] = MappingProxyType(
    {waters1987.NAME: waters1987, parke_waters1996.NAME: parke_waters1996}
)


def check_method(owner: str, method: object) -> ModuleType:
    """Return the method module for ``method`` or raise MuscleError listing the valid names."""
    return METHODS[check_choice(owner, "method", method, METHODS)]


class LinearMuscle:
    """A linear muscle: pulls skin nodes toward its bony attachment inside a cone.

    Parameters (all lengths in mm, angles in degrees):

    attachment : (3,) V1, the static bony end.
    insertion : (3,) V2, the end in the skin; only the direction V2 - V1 matters.
    zone : Omega, half-angle of the cone of influence about V1 -> V2, 0 < Omega < 90.
    fall_start : Rs, distance from V1 at which the radial factor peaks, Rs > 0.
    fall_finish : Rf, distance from V1 beyond which nothing moves, Rf > Rs.
    spring : K, 0 < K < 1, the largest fraction of its distance to V1 a node can move.
    elasticity : E >= 1; larger = stiffer, more local (A and R are raised to E).
    interpolant : name of a fall-off ramp in :data:`stimuli.muscles.interpolants.RAMPS`
        ("cosine", the paper's, by default) or a conforming callable.

    Activations are in [-1, 1]: positive pulls toward V1, negative pushes away by the same rule.
    Instances are immutable.
    """

    __slots__ = (
        "_attachment",
        "_insertion",
        "_direction",
        "_zone",
        "_rs",
        "_rf",
        "_spring",
        "_elasticity",
        "_ramp_name",
        "_ramp",
    )

    def __init__(
        self,
        attachment: object,
        insertion: object,
        zone: float,
        fall_start: float,
        fall_finish: float,
        spring: float,
        elasticity: float = 1.0,
        interpolant: str | Ramp = "cosine",
    ) -> None:
        own = "LinearMuscle"
        v1 = _vec(own, "attachment", attachment)
        v2 = _vec(own, "insertion", insertion)
        axis = v2 - v1
        length = float(np.linalg.norm(axis))
        if not length > 0.0:
            raise MuscleError(
                f"{own}: insertion = {v2.tolist()} equals attachment; "
                "allowed: any point other than the attachment"
            )
        self._zone = check_real(own, "zone", zone, lo=0.0, hi=90.0, lo_open=True, hi_open=True)
        self._rs = check_real(own, "fall_start", fall_start, lo=0.0, lo_open=True)
        self._rf = check_real(own, "fall_finish", fall_finish, lo=self._rs, lo_open=True)
        self._spring = check_real(own, "spring", spring, lo=0.0, hi=1.0, lo_open=True, hi_open=True)
        self._elasticity = check_real(own, "elasticity", elasticity, lo=1.0)
        self._ramp_name, self._ramp = resolve_ramp(own, interpolant)
        for a in (v1, v2):
            a.setflags(write=False)
        self._attachment, self._insertion = v1, v2
        self._direction = axis / length
        self._direction.setflags(write=False)

    # -- constants ------------------------------------------------------------------------
    @property
    def attachment(self) -> np.ndarray:
        """V1, (3,) float64 mm (read-only)."""
        return self._attachment

    @property
    def insertion(self) -> np.ndarray:
        """V2, (3,) float64 mm (read-only)."""
        return self._insertion

    @property
    def direction(self) -> np.ndarray:
        """Unit vector from V1 toward V2, (3,) float64 (read-only)."""
        return self._direction

    @property
    def zone(self) -> float:
        """Omega, degrees."""
        return self._zone

    @property
    def fall_start(self) -> float:
        """Rs, mm."""
        return self._rs

    @property
    def fall_finish(self) -> float:
        """Rf, mm."""
        return self._rf

    @property
    def spring(self) -> float:
        """K, dimensionless."""
        return self._spring

    @property
    def elasticity(self) -> float:
        """E, dimensionless."""
        return self._elasticity

    @property
    def interpolant(self) -> str:
        """Name of the fall-off ramp."""
        return self._ramp_name

    def __repr__(self) -> str:
        return (
            f"LinearMuscle(attachment={self._attachment.tolist()}, "
            f"insertion={self._insertion.tolist()}, zone={self._zone:g}, "
            f"fall_start={self._rs:g}, fall_finish={self._rf:g}, spring={self._spring:g}, "
            f"elasticity={self._elasticity:g}, interpolant={self._ramp_name!r})"
        )

    # -- evaluation -----------------------------------------------------------------------
    def sparse_field(
        self, points: np.ndarray, method: str = "waters1987"
    ) -> tuple[np.ndarray, np.ndarray]:
        """Displacement at activation 1 of only the nodes that move.

        ``points`` (N, 3) float64 mm, trusted (not checked). Returns ``(idx, vec)``: (M,) int64
        ascending node indices and (M, 3) float64 mm displacements.
        """
        mod = check_method("LinearMuscle", method)
        return mod.sparse_field(
            points,
            self._attachment,
            self._direction,
            math.radians(self._zone),
            self._rs,
            self._rf,
            self._spring,
            self._elasticity,
            self._ramp,
        )

    def field(self, points: object, method: str = "waters1987") -> np.ndarray:
        """Displacement (N, 3) float64 mm of each of ``points`` (N, 3) mm at activation 1."""
        p = check_points("LinearMuscle.field", "points", points)
        idx, vec = self.sparse_field(p, method)
        out = np.zeros_like(p)
        out[idx] = vec
        return out

    def displace(self, points: object, activation: float, method: str = "waters1987") -> np.ndarray:
        """New positions (N, 3) float64 mm of ``points`` (N, 3) mm at ``activation`` in [-1, 1]."""
        a = check_activation("LinearMuscle.displace", "activation", activation)
        p = check_points("LinearMuscle.displace", "points", points)
        idx, vec = self.sparse_field(p, method)
        out = np.array(p, dtype=np.float64, copy=True)
        out[idx] += a * vec
        return out

    def max_displacement(self, method: str = "waters1987") -> float:
        """Upper bound (mm) on how far any point can move for |activation| <= 1."""
        mod = check_method("LinearMuscle", method)
        if mod is waters1987:
            return waters1987.max_displacement(self._rf, self._spring)
        return parke_waters1996.max_displacement(self._rf, math.radians(self._zone))

    def reach_mask(self, points: np.ndarray, margin: float | np.ndarray) -> np.ndarray:
        """(N,) bool: nodes of ``points`` (N, 3) mm within Rf + ``margin`` mm of V1, i.e. every
        node that could move if it were first displaced by at most ``margin`` (scalar or (N,))."""
        d = points - self._attachment
        lim = self._rf + margin
        return np.einsum("ij,ij->i", d, d) <= lim * lim
