"""Weighted rotation about a fixed axis: the mechanism shared by the jaw and the eyelids.

Each node i with weight w_i in [0, 1] is rotated about the line through ``pivot`` along ``axis``
by the angle ``w_i * theta`` (right-hand rule: a positive angle turns counter-clockwise when
looking from the tip of ``axis`` back toward the pivot).

Why rotate by ``w * theta`` rather than rotate by ``theta`` and blend ``(1 - w) p + w R p``:
the blended point lies on the chord between p and R p, so partly weighted skin is pulled toward
the axis (by 1 - cos(theta/2) of its radius at w = 1/2: 3.4 % at 30 degrees), which shrinks the
cheeks and lower lip as the jaw opens. Rotating by the scaled angle keeps every node at its
distance from the axis and on its own circle, so the chin-to-cheek transition bends smoothly with
no loss of volume; w = 1 nodes move rigidly with the mandible, w = 0 nodes stay put, and the
motion is smooth in w (the weights' smoothness carries over to the surface).
"""

from __future__ import annotations

import numpy as np

from .errors import MuscleError, check_points, check_real, check_vector

__all__ = ["WeightedHinge", "rotate_about_axis"]


def rotate_about_axis(
    points: np.ndarray, pivot: np.ndarray, axis: np.ndarray, angle_rad: np.ndarray | float
) -> np.ndarray:
    """Rotate ``points`` (M, 3) mm about the line through ``pivot`` (3,) along unit ``axis`` (3,)
    by ``angle_rad`` (scalar or (M,) radians, one per point). Returns (M, 3) float64 mm."""
    v = points - pivot
    c = np.cos(angle_rad)
    s = np.sin(angle_rad)
    kx, ky, kz = axis
    kv1c = (v @ axis) * (1.0 - c)
    cross = np.empty_like(v)
    cross[:, 0] = ky * v[:, 2] - kz * v[:, 1]
    cross[:, 1] = kz * v[:, 0] - kx * v[:, 2]
    cross[:, 2] = kx * v[:, 1] - ky * v[:, 0]
    if np.ndim(c):
        c = c[:, None]
        s = s[:, None]
    return pivot + v * c + cross * s + np.multiply.outer(kv1c, axis)


class WeightedHinge:
    """Rotation of weighted nodes about a fixed axis (see module docstring).

    pivot : (3,) mm, any point on the axis.
    axis : (3,) direction of the axis (normalised internally; must be non-zero).
    weights : (N,) float in [0, 1], one per node of the meshes it will rotate.
    """

    _owner = "WeightedHinge"
    _max_angle = 180.0

    __slots__ = ("_pivot", "_axis", "_weights", "_moving")

    def __init__(self, pivot: object, axis: object, weights: object) -> None:
        own = self._owner
        self._pivot = check_vector(own, "pivot", pivot)
        a = check_vector(own, "axis", axis, nonzero=True)
        self._axis = a / np.linalg.norm(a)
        try:
            w = np.array(weights, dtype=np.float64)
        except (TypeError, ValueError):
            raise MuscleError(
                f"{own}: weights = {weights!r}; allowed: a 1-D array of numbers in [0, 1]"
            ) from None
        if w.ndim != 1:
            raise MuscleError(
                f"{own}: weights has shape {w.shape}; allowed: a 1-D array of finite numbers "
                "in [0, 1], one per node"
            )
        bad = w[~(np.isfinite(w) & (w >= 0.0) & (w <= 1.0))]
        if bad.size:
            raise MuscleError(
                f"{own}: weights has {bad.size} bad entries, e.g. {bad[:5].tolist()}; "
                "allowed: a 1-D array of finite numbers in [0, 1]"
            )
        self._weights = w
        self._moving = np.flatnonzero(w > 0.0)
        for arr in (self._pivot, self._axis, self._weights, self._moving):
            arr.setflags(write=False)

    @property
    def pivot(self) -> np.ndarray:
        """(3,) float64 mm (read-only)."""
        return self._pivot

    @property
    def axis(self) -> np.ndarray:
        """(3,) float64 unit vector (read-only)."""
        return self._axis

    @property
    def weights(self) -> np.ndarray:
        """(N,) float64 in [0, 1] (read-only)."""
        return self._weights

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(pivot={self._pivot.tolist()}, axis={self._axis.tolist()}, "
            f"weights=<{self._weights.size} nodes>)"
        )

    def check_angle(self, angle_deg: object) -> float:
        """Return ``angle_deg`` as float if finite and within +-_max_angle, else MuscleError."""
        m = self._max_angle
        return check_real(self._owner, "angle_deg", angle_deg, lo=-m, hi=m)

    def rotate(self, points: object, angle_deg: float) -> np.ndarray:
        """Positions (N, 3) float64 mm after rotating node i of ``points`` (N, 3) mm by
        ``angle_deg * weights[i]`` degrees about the axis."""
        theta = np.radians(self.check_angle(angle_deg))
        p = check_points(f"{self._owner}.rotate", "points", points, n=self._weights.size)
        out = np.array(p, dtype=np.float64, copy=True)
        if theta != 0.0:
            self.rotate_into(out, theta)
        return out

    def rotate_into(self, out: np.ndarray, theta_rad: float) -> None:
        """In place: rotate the weighted nodes of ``out`` (N, 3) float64 by ``theta_rad * w``."""
        idx = self._moving
        out[idx] = rotate_about_axis(
            out[idx], self._pivot, self._axis, theta_rad * self._weights[idx]
        )
