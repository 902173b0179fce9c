"""Eyelashes as geometry: thin tapered strands rooted along each lid margin.

Each strand is a curve from its root on the margin, ``p(t) = root + L (t out + t^2 curl up)``
for t in [0, 1] (``out`` points away from the eyeball centre, ``up`` is +y for the upper lid
and -y for the lower), cut into ``segments`` quads whose width tapers from ``root_width`` to a
tenth of it; quads are two-sided (cards).  Strand length follows ``sin(pi s)^0.5`` along the
margin (s = 0 at the inner corner, 1 at the outer) scaled to ``length``, with a seeded jitter
of length, spacing and direction, so the row reads as hair and not as a comb.  Upper lashes
turn with the upper lid (:mod:`stimuli.face.skinlids`); lower lashes stay.
"""

from __future__ import annotations

import numpy as np


def strands(
    roots: np.ndarray,
    out: np.ndarray,
    up: np.ndarray,
    lengths: np.ndarray,
    curl: float,
    root_width: float,
    segments: int = 4,
    two_sided: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Vertices ((S * (segments + 1) * 2, 3) mm) and triangles of S strands (both windings
    where ``two_sided``; else facing ``up``).

    ``roots``, ``out``, ``up``: (S, 3); ``lengths``: (S,) mm; ``curl``: how far the tip bends
    toward ``up``, as a fraction of the length."""
    s = len(roots)
    t = np.linspace(0.0, 1.0, segments + 1)
    centre = (
        roots[:, None, :]
        + lengths[:, None, None] * (t[None, :, None] * out[:, None, :])
        + (lengths * curl)[:, None, None] * (t[None, :, None] ** 2 * up[:, None, :])
    )
    side = np.cross(out, up)
    side /= np.maximum(np.linalg.norm(side, axis=1, keepdims=True), 1e-9)
    half = 0.5 * root_width * (1.0 - 0.9 * t)
    left = centre - half[None, :, None] * side[:, None, :]
    right = centre + half[None, :, None] * side[:, None, :]
    verts = np.stack([left, right], axis=2).reshape(-1, 3)
    n = segments + 1
    k = np.arange(segments)
    base = (np.arange(s)[:, None] * n + k[None, :]) * 2
    a, b, c, d = base, base + 1, base + 3, base + 2
    tri = np.concatenate([np.stack([a, b, c], -1), np.stack([a, c, d], -1)], axis=1).reshape(-1, 3)
    if not two_sided:
        # Face ``up``: flip where the winding's normal points the other way.
        v = verts
        n = np.cross(v[tri[:, 1]] - v[tri[:, 0]], v[tri[:, 2]] - v[tri[:, 0]])
        s_up = np.repeat(up, 2 * segments, axis=0)
        flip = (n * s_up).sum(axis=1) < 0
        tri[flip] = tri[flip][:, ::-1]
        return verts, tri.astype(np.int64)
    return verts, np.concatenate([tri, tri[:, ::-1]]).astype(np.int64)


def lash_row(
    lid,
    upper: bool,
    count: int,
    length: float,
    curl: float,
    root_width: float,
    seed: int,
    span: tuple[float, float],
    lift: float = 1.0,
) -> tuple[np.ndarray, np.ndarray]:
    """One row of lashes on ``lid`` (a :class:`~stimuli.face.skinlids.SkinLid`), between the
    lateral offsets ``span`` (mm: the medial and lateral canthi)."""
    rng = np.random.default_rng(seed)
    u0, u1 = span
    s = (np.arange(count) + 0.5 + rng.uniform(-0.35, 0.35, count)) / count
    u = u0 + (u1 - u0) * s
    roots = lid.margin_points(u, upper)
    sign = 1.0 if upper else -1.0
    out = roots - lid.pivot
    out /= np.linalg.norm(out, axis=1, keepdims=True)
    out[:, 1] += sign * lift  # lashes leave the margin tilted away from the eye's opening
    out /= np.linalg.norm(out, axis=1, keepdims=True)
    out += rng.normal(scale=0.08, size=out.shape)
    # Lashes sweep outward toward the outer corner.
    lateral = np.array([1.0 if lid.side == "l" else -1.0, 0.0, 0.0])
    out += 0.35 * s[:, None] ** 2 * lateral
    out /= np.linalg.norm(out, axis=1, keepdims=True)
    up = np.broadcast_to([0.0, sign, 0.0], out.shape).copy()
    lengths = length * np.sin(np.pi * np.clip(s, 0.02, 0.98)) ** 0.5
    lengths *= rng.uniform(0.8, 1.1, count)
    return strands(roots, out, up, lengths, curl, root_width, segments=2)
