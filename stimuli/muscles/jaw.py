"""The jaw: a weighted rotation about the mandible (condyle) axis (docs/muscle-model.md).

Each node i turns by ``angle_deg * w_i`` about the line through both condyles (weighted by
scaling the angle, not by blending rotated and rest positions; see
:mod:`stimuli.muscles.hinge` for why). Weights are 1 on the chin, lower lip and lower teeth, 0
above the upper lip, smooth in between. The sign of the angle follows the right-hand rule about
``axis``: with the condyles behind and above the chin and ``axis`` = +x (toward the face's left),
a positive angle opens the mouth (the chin moves down and back).
"""

from __future__ import annotations

from .hinge import WeightedHinge

__all__ = ["Jaw"]


class Jaw(WeightedHinge):
    """Jaw(pivot, axis, weights).

    pivot : (3,) mm, a point on the condyle axis.
    axis : (3,) direction of the condyle axis (normalised internally).
    weights : (N,) in [0, 1], per node.

    ``.rotate(points, angle_deg)`` -> (N, 3): each node rotated by ``angle_deg * w`` degrees
    (|angle_deg| <= 90). Nodes with w = 1 move rigidly.
    """

    _owner = "Jaw"
    _max_angle = 90.0
    __slots__ = ()
