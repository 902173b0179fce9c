"""The elliptical sphincter muscle (orbicularis oris / oculi), after Waters (1987).

Reference: K. Waters, "A Muscle Model for Animating Three-Dimensional Facial Expression",
SIGGRAPH '87 (sphincter muscles, Figs. 8 and 9); restated in docs/muscle-model.md.

For a node with local offset (x, y, z) = axes @ (p - C) (mm):

* r = sqrt((x / Lx)^2 + (y / Ly)^2); nodes with r >= 1 do not move;
* R = cos(r pi/2)^E;
* the node moves by -a T R (x, y) in the local x-y plane (drawn toward the centre like a string
  bag) plus a P R along local +z (lip protrusion), then mapped back to world axes.

Extension (not in the paper): ``depth``. The paper's elliptical zone is a cylinder, unbounded
along local z, so on a closed head mesh it would also grab the teeth, the inner mouth and the back
of the head. With ``depth`` (mm) set, R is multiplied by cos(|z| / depth * pi/2) and nodes with
|z| >= depth do not move. ``depth=None`` (the default) is the paper's unbounded cylinder.
"""

from __future__ import annotations

import numpy as np

from .errors import MuscleError, check_activation, check_points, check_real, check_vector

__all__ = ["SphincterMuscle", "check_axes"]


def check_axes(owner: str, axes: object) -> np.ndarray:
    """Return ``axes`` as a (3, 3) float64 rotation (rows = local x, y, z) or raise MuscleError.

    The rows must be orthonormal (to 1e-6) and right-handed (determinant +1). ``None`` -> identity.
    """
    allowed = "a 3x3 rotation matrix whose rows are local x, y, z (orthonormal, right-handed)"
    if axes is None:
        return np.eye(3)
    try:
        m = np.asarray(axes, dtype=np.float64)
    except (TypeError, ValueError):
        raise MuscleError(f"{owner}: axes = {axes!r}; allowed: {allowed}") from None
    if (
        m.shape != (3, 3)
        or not np.all(np.isfinite(m))
        or not np.allclose(m @ m.T, np.eye(3), atol=1e-6)
        or np.linalg.det(m) <= 0.0
    ):
        raise MuscleError(f"{owner}: axes = {m.tolist()}; allowed: {allowed}")
    return m.copy()


class SphincterMuscle:
    """An elliptical sphincter: draws nodes toward its centre and (optionally) pushes them out.

    Parameters (mm unless stated):

    center : (3,) C, the centre of the ellipse.
    semi_axes : (Lx, Ly), semi-axes along local x and y, both > 0.
    tension : T, 0 < T < 1, the largest fraction of its in-plane offset a node can move.
    elasticity : E >= 1; larger = influence more concentrated near the centre.
    protrusion : P, distance along local +z that a node at the centre moves at activation 1
        (finite; negative retracts).
    axes : (3, 3) rotation whose ROWS are local x (across the mouth), y (up), z (out of the face);
        default identity = world axes.
    depth : optional half-thickness (mm, > 0) of the zone along local z (extension; see module).

    Activations are in [-1, 1]; negative relaxes outward by the same rule. Immutable.
    """

    __slots__ = (
        "_center",
        "_lx",
        "_ly",
        "_tension",
        "_elasticity",
        "_protrusion",
        "_axes",
        "_depth",
    )

    def __init__(
        self,
        center: object,
        semi_axes: object,
        tension: float,
        elasticity: float = 1.0,
        protrusion: float = 0.0,
        axes: object = None,
        depth: float | None = None,
    ) -> None:
        own = "SphincterMuscle"
        self._center = check_vector(own, "center", center)
        try:
            lx, ly = semi_axes  # type: ignore[misc]
        except (TypeError, ValueError):
            raise MuscleError(
                f"{own}: semi_axes = {semi_axes!r}; allowed: two finite numbers (Lx, Ly) > 0 in mm"
            ) from None
        self._lx = check_real(own, "semi_axes[0] (Lx)", lx, lo=0.0, lo_open=True)
        self._ly = check_real(own, "semi_axes[1] (Ly)", ly, lo=0.0, lo_open=True)
        self._tension = check_real(
            own, "tension", tension, lo=0.0, hi=1.0, lo_open=True, hi_open=True
        )
        self._elasticity = check_real(own, "elasticity", elasticity, lo=1.0)
        self._protrusion = check_real(own, "protrusion", protrusion)
        self._axes = check_axes(own, axes)
        self._depth = (
            None if depth is None else check_real(own, "depth", depth, lo=0.0, lo_open=True)
        )
        self._center.setflags(write=False)
        self._axes.setflags(write=False)

    @property
    def center(self) -> np.ndarray:
        """C, (3,) float64 mm (read-only)."""
        return self._center

    @property
    def semi_axes(self) -> tuple[float, float]:
        """(Lx, Ly) mm."""
        return (self._lx, self._ly)

    @property
    def tension(self) -> float:
        """T, dimensionless."""
        return self._tension

    @property
    def elasticity(self) -> float:
        """E, dimensionless."""
        return self._elasticity

    @property
    def protrusion(self) -> float:
        """P, mm."""
        return self._protrusion

    @property
    def axes(self) -> np.ndarray:
        """(3, 3) float64, rows = local x, y, z (read-only)."""
        return self._axes

    @property
    def depth(self) -> float | None:
        """Half-thickness along local z in mm, or None (unbounded, the paper's)."""
        return self._depth

    def __repr__(self) -> str:
        return (
            f"SphincterMuscle(center={self._center.tolist()}, semi_axes=({self._lx:g}, "
            f"{self._ly:g}), tension={self._tension:g}, elasticity={self._elasticity:g}, "
            f"protrusion={self._protrusion:g}, axes={self._axes.tolist()}, depth={self._depth})"
        )

    def _local(self, points: np.ndarray) -> np.ndarray:
        return (points - self._center) @ self._axes.T

    def sparse_field(
        self, points: np.ndarray, method: str | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Displacement at activation 1 of only the nodes that move.

        ``points`` (N, 3) float64 mm, trusted. ``method`` is ignored (one formula; accepted so a
        model can treat all muscles alike). Returns ``(idx, vec)``: (M,) int64 ascending indices
        and (M, 3) float64 mm world-frame displacements.
        """
        del method
        loc = self._local(points)
        r2 = (loc[:, 0] / self._lx) ** 2 + (loc[:, 1] / self._ly) ** 2
        inside = r2 < 1.0
        if self._depth is not None:
            inside &= np.abs(loc[:, 2]) < self._depth
        idx = np.flatnonzero(inside)
        lo = loc[idx]
        w = np.cos(np.sqrt(r2[idx]) * (np.pi / 2.0))
        if self._elasticity != 1.0:
            w = w**self._elasticity
        if self._depth is not None:
            w = w * np.cos(np.abs(lo[:, 2]) / self._depth * (np.pi / 2.0))
        disp = np.empty_like(lo)
        disp[:, 0] = -self._tension * w * lo[:, 0]
        disp[:, 1] = -self._tension * w * lo[:, 1]
        disp[:, 2] = self._protrusion * w
        return idx, disp @ self._axes

    def field(self, points: object) -> np.ndarray:
        """Displacement (N, 3) float64 mm of each of ``points`` (N, 3) mm at activation 1."""
        p = check_points("SphincterMuscle.field", "points", points)
        idx, vec = self.sparse_field(p)
        out = np.zeros_like(p)
        out[idx] = vec
        return out

    def displace(self, points: object, activation: float) -> np.ndarray:
        """New positions (N, 3) float64 mm of ``points`` (N, 3) mm at ``activation`` in [-1, 1]."""
        a = check_activation("SphincterMuscle.displace", "activation", activation)
        p = check_points("SphincterMuscle.displace", "points", points)
        idx, vec = self.sparse_field(p)
        out = np.array(p, dtype=np.float64, copy=True)
        out[idx] += a * vec
        return out

    def max_displacement(self, method: str | None = None) -> float:
        """Upper bound (mm) on how far any point can move for |activation| <= 1."""
        del method
        return float(np.hypot(self._tension * max(self._lx, self._ly), self._protrusion))

    def reach_mask(self, points: np.ndarray, margin: float | np.ndarray) -> np.ndarray:
        """(N,) bool: nodes that could move if first displaced by at most ``margin`` mm (scalar or (N,))
        (a box around the ellipse in local x, y, and the slab |z| < depth + margin if bounded)."""
        loc = self._local(points)
        mask = (np.abs(loc[:, 0]) <= self._lx + margin) & (np.abs(loc[:, 1]) <= self._ly + margin)
        if self._depth is not None:
            mask &= np.abs(loc[:, 2]) <= self._depth + margin
        return mask
