"""Waters' linear (parallel) muscle, as published.

Reference: K. Waters, "A Muscle Model for Animating Three-Dimensional Facial Expression",
Computer Graphics (Proc. SIGGRAPH '87) 21(4):17-24, 1987. The equations below are the ones in
docs/muscle-model.md, which restates the paper's equations and says where they were interpreted.

For a node p (mm), with V1 the bony attachment, V2 the insertion, D = |p - V1| and mu the angle
between (V2 - V1) and (p - V1):

* nodes with D = 0, mu > Omega or D > Rf do not move;
* A = f(mu / Omega)                      (angular fall-off; f = cos(x pi/2) in the paper)
* R = f(1 - D / Rs)            D <= Rs   (radial rise from the attachment to Rs)
  R = f((D - Rs) / (Rf - Rs))  Rs < D <= Rf
* p' = p + a K A^E R^E (V1 - p).

With 0 < K < 1 and |a| <= 1 a node moves along the line to V1 by less than its distance, so it can
never reach or pass the attachment. The displacement is linear in the activation ``a``.
"""

from __future__ import annotations

import numpy as np

from .interpolants import Ramp

__all__ = ["NAME", "max_displacement", "sparse_field"]

NAME = "waters1987"


def sparse_field(
    points: np.ndarray,
    attachment: np.ndarray,
    direction: np.ndarray,
    zone_rad: float,
    rs: float,
    rf: float,
    spring: float,
    elasticity: float,
    ramp: Ramp,
) -> tuple[np.ndarray, np.ndarray]:
    """Displacement at activation 1 of the nodes the muscle moves.

    Parameters: ``points`` (N, 3) float64 mm; ``attachment`` V1 (3,) mm; ``direction`` unit
    (V2 - V1) (3,); ``zone_rad`` Omega in radians; ``rs``, ``rf`` mm; ``spring`` K; ``elasticity``
    E; ``ramp`` the fall-off shape.

    Returns ``(idx, vec)``: ``idx`` (M,) int64 indices into ``points`` of nodes with
    0 < D <= Rf and mu <= Omega, ascending; ``vec`` (M, 3) float64 mm, their displacement.
    Every other node's displacement is exactly zero.
    """
    d = points - attachment
    d2 = np.einsum("ij,ij->i", d, d)
    idx = np.flatnonzero((d2 > 0.0) & (d2 <= rf * rf))
    dv = d[idx]
    dist = np.sqrt(d2[idx])
    along = dv @ direction
    cx = dv[:, 1] * direction[2] - dv[:, 2] * direction[1]
    cy = dv[:, 2] * direction[0] - dv[:, 0] * direction[2]
    cz = dv[:, 0] * direction[1] - dv[:, 1] * direction[0]
    mu = np.arctan2(np.sqrt(cx * cx + cy * cy + cz * cz), along)
    keep = mu <= zone_rad
    idx, dv, dist, mu = idx[keep], dv[keep], dist[keep], mu[keep]
    ang = ramp(np.clip(mu / zone_rad, 0.0, 1.0))
    x = np.where(dist <= rs, 1.0 - dist / rs, (dist - rs) / (rf - rs))
    rad = ramp(np.clip(x, 0.0, 1.0))
    frac = ang * rad
    if elasticity != 1.0:
        frac = frac**elasticity
    return idx, (-spring * frac)[:, None] * dv


def max_displacement(rf: float, spring: float) -> float:
    """Upper bound (mm) on |displacement| anywhere for |a| <= 1: K * Rf."""
    return spring * rf
