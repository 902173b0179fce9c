"""Eyelids, eyeball gaze and pupil dilation (docs/muscle-model.md). Simple rigid motions.

* :class:`Eyelid`: lid nodes rotate about a horizontal axis through the eyeball centre by a
  weighted angle (the same mechanism as the jaw, :mod:`stimuli.muscles.hinge`): weight 1 on the
  lid margin, falling to 0 toward the brow. With ``axis`` = +x (toward the face's left) a
  POSITIVE angle turns the front of the lid downward: it closes the upper lid (and opens a lower
  lid).
* :class:`Eyeball`: the eyeball's nodes turn rigidly about its centre for gaze. The rest gaze is
  +z (the face looks toward +z). ``yaw`` (degrees) turns the gaze toward +x, ``pitch`` (degrees)
  toward +y: the rotation is R = Ry(yaw) @ Rx(-pitch), so the gaze direction is
  (cos(pitch) sin(yaw), sin(pitch), cos(pitch) cos(yaw)).
* :class:`Pupil`: the pupil-rim nodes scale radially about the pupil centre within the iris
  plane (the plane through ``center`` normal to ``normal``); the component along the normal is
  kept. Apply it at rest, before :meth:`Eyeball.turn` (whose rotation carries the rim along).
"""

from __future__ import annotations

import numpy as np

from .errors import MuscleError, check_indices, check_points, check_real, check_vector
from .hinge import WeightedHinge

__all__ = ["Eyeball", "Eyelid", "Pupil", "gaze_rotation"]


class Eyelid(WeightedHinge):
    """Eyelid(pivot, axis, weights): ``pivot`` (3,) mm the eyeball centre, ``axis`` (3,) the
    horizontal lid axis, ``weights`` (N,) in [0, 1]. ``.rotate(points, angle_deg)`` -> (N, 3),
    each node turned by ``angle_deg * w`` (|angle_deg| <= 90)."""

    _owner = "Eyelid"
    _max_angle = 90.0
    __slots__ = ()


def gaze_rotation(yaw_deg: float, pitch_deg: float) -> np.ndarray:
    """(3, 3) float64 rotation Ry(yaw) @ Rx(-pitch) (degrees); maps +z to the gaze direction."""
    y, p = np.radians(yaw_deg), np.radians(pitch_deg)
    cy, sy, cp, sp_ = np.cos(y), np.sin(y), np.cos(p), np.sin(p)
    ry = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cp, sp_], [0.0, -sp_, cp]])  # Rx(-pitch)
    return ry @ rx


class Eyeball:
    """Eyeball(center, node_indices): ``center`` (3,) mm, ``node_indices`` (k,) int, the nodes
    that turn rigidly with the eye (sclera, iris, pupil, cornea)."""

    __slots__ = ("_center", "_nodes")

    def __init__(self, center: object, node_indices: object) -> None:
        self._center = check_vector("Eyeball", "center", center)
        self._nodes = check_indices("Eyeball", "node_indices", node_indices)
        if self._nodes.size == 0:
            raise MuscleError("Eyeball: node_indices is empty; allowed: at least one node index")

    @property
    def center(self) -> np.ndarray:
        """(3,) float64 mm."""
        return self._center.copy()

    @property
    def nodes(self) -> np.ndarray:
        """(k,) int64 node indices."""
        return self._nodes.copy()

    @staticmethod
    def gaze(yaw_deg: float, pitch_deg: float) -> np.ndarray:
        """(3,) unit gaze direction for ``yaw_deg``, ``pitch_deg`` (see module docstring)."""
        return gaze_rotation(yaw_deg, pitch_deg)[:, 2].copy()

    def turn(self, points: object, yaw_deg: float, pitch_deg: float) -> np.ndarray:
        """Positions (N, 3) float64 mm with the eyeball's nodes turned about its centre.

        |yaw_deg|, |pitch_deg| <= 90.
        """
        y = check_real("Eyeball.turn", "yaw_deg", yaw_deg, lo=-90.0, hi=90.0)
        pt = check_real("Eyeball.turn", "pitch_deg", pitch_deg, lo=-90.0, hi=90.0)
        p = check_points("Eyeball.turn", "points", points)
        if self._nodes.max() >= p.shape[0]:
            raise MuscleError(
                f"Eyeball.turn: points has {p.shape[0]} rows; allowed: > {self._nodes.max()} rows"
            )
        out = np.array(p, dtype=np.float64, copy=True)
        rot = gaze_rotation(y, pt)
        out[self._nodes] = self._center + (p[self._nodes] - self._center) @ rot.T
        return out


class Pupil:
    """Pupil(center, normal, rim_indices): ``center`` (3,) mm the pupil centre, ``normal`` (3,)
    the iris-plane normal (outward, normalised internally), ``rim_indices`` (k,) int the nodes of
    the pupil rim."""

    __slots__ = ("_center", "_normal", "_rim")

    def __init__(self, center: object, normal: object, rim_indices: object) -> None:
        self._center = check_vector("Pupil", "center", center)
        n = check_vector("Pupil", "normal", normal, nonzero=True)
        self._normal = n / np.linalg.norm(n)
        self._rim = check_indices("Pupil", "rim_indices", rim_indices)
        if self._rim.size == 0:
            raise MuscleError("Pupil: rim_indices is empty; allowed: at least one node index")

    def radius(self, points: object) -> float:
        """Mean in-plane distance (mm) of the rim nodes from the centre."""
        p = check_points("Pupil.radius", "points", points)
        v = p[self._rim] - self._center
        v -= np.multiply.outer(v @ self._normal, self._normal)
        return float(np.mean(np.linalg.norm(v, axis=1)))

    def dilate(self, points: object, scale: float) -> np.ndarray:
        """Positions (N, 3) float64 mm with the rim scaled by ``scale`` in (0, 4] about the centre,
        in the iris plane (> 1 dilates, < 1 constricts; 4 spans the 2-8 mm range of pupils)."""
        s = check_real("Pupil.dilate", "scale", scale, lo=0.0, hi=4.0, lo_open=True)
        p = check_points("Pupil.dilate", "points", points)
        if self._rim.max() >= p.shape[0]:
            raise MuscleError(
                f"Pupil.dilate: points has {p.shape[0]} rows; allowed: > {self._rim.max()} rows"
            )
        out = np.array(p, dtype=np.float64, copy=True)
        v = p[self._rim] - self._center
        along = np.multiply.outer(v @ self._normal, self._normal)
        out[self._rim] = self._center + along + s * (v - along)
        return out
