"""Degrees of mobility: a per-node bound on total displacement and the smooth clamp to it.

Waters (1987) limits how far each skin node can move ("degrees of mobility"), found by
preprocessing the rig, because several muscles pulling on one node (a *common attractor*) would
otherwise add up to displacements no face can make. The paper gives the idea, not a formula; this
module is lipstim's reading of it (see docs/muscle-model.md, "Interpretation choices"):

* ``reach_i`` = the largest displacement any *single* muscle of the rig gives node i at full
  activation (mm). A node no muscle moves has reach 0.
* ``bound_i = min(ceiling, HEADROOM * reach_i)`` (mm), ceiling 25 mm by default (the paper: nodes
  rarely move more than 25 mm). So a combination of muscles may move a node up to 1.5 times as far
  as its strongest single muscle does, and never more than the ceiling.
* the clamp maps a displacement d to d * f(|d|) / |d| with
  ``f(m) = m`` for m <= k = KNEE * bound, and ``f(m) = k + (bound - k) tanh((m - k) / (bound - k))``
  above. f is C2 at the knee (value, slope 1 and curvature 0 all match), strictly increasing, and
  below ``bound`` for every finite m. With KNEE = 1/HEADROOM, one muscle alone is never altered by
  the clamp unless the ceiling caps its node.
"""

from __future__ import annotations

import numpy as np

__all__ = ["HEADROOM", "KNEE", "node_bounds", "smooth_clamp"]

#: A node may move up to this multiple of its strongest single muscle's displacement.
HEADROOM = 1.5
#: Fraction of the bound up to which the clamp is the identity.
KNEE = 1.0 / HEADROOM


def node_bounds(reach: np.ndarray, ceiling: float) -> np.ndarray:
    """(N,) float64 mm: ``min(ceiling, HEADROOM * reach)`` for ``reach`` (N,) mm."""
    return np.minimum(ceiling, HEADROOM * reach)


def smooth_clamp(disp: np.ndarray, bound: np.ndarray) -> np.ndarray:
    """Clamp displacements ``disp`` (M, 3) mm smoothly to magnitudes below ``bound`` (M,) mm.

    Returns a new (M, 3) float64 array; directions are kept. Nodes with bound 0 do not move.
    """
    out = np.array(disp, dtype=np.float64, copy=True)
    mag = np.sqrt(np.einsum("ij,ij->i", out, out))
    knee = KNEE * bound
    over = np.flatnonzero(mag > knee)
    if over.size:
        m, b, k = mag[over], bound[over], knee[over]
        soft = b - k
        with np.errstate(divide="ignore", invalid="ignore"):
            new = k + soft * np.tanh((m - k) / soft)
            scale = np.where(soft > 0.0, new / m, 0.0)
        out[over] *= scale[:, None]
    return out
