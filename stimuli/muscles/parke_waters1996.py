"""The linear muscle as coded in the book's SimpleFace program (method ``"parke-waters-1996"``).

Reference: F. I. Parke and K. Waters, *Computer Facial Animation*, A K Peters, 1996, appendix
("SimpleFace"); restated in docs/muscle-model.md. Offered for users
who know the book code; it is never the default.

For a node p (mm), with D = |p - V1| and mu the angle between (V2 - V1) and (p - V1), nodes with
0 < D <= Rf and mu <= Omega (both tests inclusive) move by

* A = 1 - cos(mu) / cos(Omega)         (<= 0 inside the zone, 0 on its edge)
* R = 1                        D < Rs
  R = f((D - Rs) / (Rf - Rs))  Rs <= D <= Rf   (f = cos(x pi/2) in the book)
* p' = p + a A R (p - V1)

There is no clamping: because A reaches 1 - 1/cos(Omega), a wide zone moves nodes on the axis by
more than their distance to V1, i.e. past the attachment (for Omega > 60 degrees, |A| > 1). The
spring constant K and the elasticity E of the muscle do not enter these equations; the
interpolant, if not the cosine, replaces the cosine of R's fall-off. Linear in ``a``.
"""

from __future__ import annotations

import math

import numpy as np

from .interpolants import Ramp

__all__ = ["NAME", "max_displacement", "sparse_field"]

NAME = "parke-waters-1996"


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
    """Displacement at activation 1 of the nodes the muscle moves (``spring``, ``elasticity``
    unused; same signature as :func:`stimuli.muscles.waters1987.sparse_field`).

    Returns ``(idx, vec)``: ``idx`` (M,) int64 ascending indices of nodes with 0 < D <= Rf and
    mu <= Omega; ``vec`` (M, 3) float64 mm. Every other node's displacement is exactly zero.
    """
    del spring, elasticity  # not part of the book's equations
    d = points - attachment
    d2 = np.einsum("ij,ij->i", d, d)
    idx = np.flatnonzero((d2 > 0.0) & (d2 <= rf * rf))
    dv = d[idx]
    dist = np.sqrt(d2[idx])
    cos_mu = np.clip((dv @ direction) / dist, -1.0, 1.0)
    # mu <= Omega  <=>  cos(mu) >= cos(Omega); compare angles to keep the test inclusive at
    # exactly mu = Omega despite rounding in the cosine.
    mu = np.arccos(cos_mu)
    keep = mu <= zone_rad
    idx, dv, dist, cos_mu = idx[keep], dv[keep], dist[keep], cos_mu[keep]
    ang = 1.0 - cos_mu / math.cos(zone_rad)
    rad = np.where(dist < rs, 1.0, ramp(np.clip((dist - rs) / (rf - rs), 0.0, 1.0)))
    return idx, (ang * rad)[:, None] * dv


def max_displacement(rf: float, zone_rad: float) -> float:
    """Upper bound (mm) on |displacement| anywhere for |a| <= 1: (1/cos(Omega) - 1) * Rf."""
    return (1.0 / math.cos(zone_rad) - 1.0) * rf
