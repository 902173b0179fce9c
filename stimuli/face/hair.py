"""Hair as geometry: brows of single strands on the skin, and a short haircut as a shell.

* **Brows** (part ``brows``).  Each brow is a band above the eye in lipstim's face frame:
  from ``medial_u`` to ``lateral_u`` mm lateral of the eye centre, its lower edge at
  ``y(s) = base + arch * sin(pi s^0.7) - tail_drop * s^4`` (s = 0 medial, 1 lateral) above
  the eye centre, its height ``thickness * (1 - 0.6 s)``.  Roots are drawn uniformly in the
  band (seeded) and laid on the skin (the nearest front-facing skin vertex, lifted
  ``lift_mm`` along its normal).  Hairs point up and out at the head of the brow and turn
  laterally along it, as brow hair grows; each is a strand (:func:`stimuli.face.lashes.strands`)
  lying almost flat on the skin.  Every strand follows the skin vertex it is rooted on, so
  the brows move with frontalis and corrugator.
* **Haircut** (part ``hair``).  The skin faces above a hairline (its height ``hairline_y``,
  mm above the eye centres, given at azimuths around the head: 0 = the forehead, 180 = the
  nape) are copied and pushed out along the vertex normals by ``thickness`` mm on the crown
  (``side_thickness`` at the temples).  It runs on ``taper_mm`` past the hairline, its
  thickness falling smoothly to -0.8 mm (under the skin), so the hairline is the smooth curve
  where the shell comes out of the skin, not a row of faces.  The shell follows the skin.
"""

from __future__ import annotations

import numpy as np

from stimuli.face.lashes import strands
from stimuli.face.mesh import vertex_normals, vertex_normals_operator


def skin_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(N, 3) float64 unit normals of the skin at rest."""
    op = vertex_normals_operator(len(vertices), faces)
    return vertex_normals(vertices, faces, op).astype(np.float64)


def brow_strands(skin, normals, centre, side: str, p: dict, seed: int):
    """One brow: (vertices (V, 3) mm, triangles (T, 3), root skin vertex per vertex (V,))."""
    rng = np.random.default_rng(seed)
    sign = 1.0 if side == "l" else -1.0
    n = int(p["count"])
    s = rng.uniform(0.0, 1.0, n)
    u = p["medial_u"] + (p["lateral_u"] - p["medial_u"]) * s
    low = p["base"] + p["arch"] * np.sin(np.pi * s**0.7) - p["tail_drop"] * s**4
    h = p["thickness"] * (1.0 - 0.6 * s) * rng.uniform(0.0, 1.0, n) ** 0.8
    targets = np.stack([centre[0] + sign * u, centre[1] + low + h], axis=1)
    front = np.flatnonzero(
        (normals[:, 2] > 0.2)
        & (np.abs(skin[:, 0] - centre[0]) < 30)
        & (skin[:, 1] > centre[1])
        & (skin[:, 2] > centre[2])
    )
    d = np.linalg.norm(skin[front, None, :2] - targets[None, :, :], axis=2)
    root_v = front[np.argmin(d, axis=0)]
    nrm = normals[root_v]
    roots = skin[root_v].copy()
    roots[:, :2] = targets
    roots += nrm * p["lift_mm"]
    # Growth direction: up at the head of the brow, turning lateral (and a little down).
    ang = np.radians(80.0 - 95.0 * s**0.6 + rng.normal(0.0, 8.0, n))
    direction = np.stack([sign * np.cos(ang), np.sin(ang), np.zeros(n)], axis=1)
    direction -= (direction * nrm).sum(1, keepdims=True) * nrm  # onto the skin's plane
    direction /= np.maximum(np.linalg.norm(direction, axis=1, keepdims=True), 1e-9)
    lengths = p["length"] * rng.uniform(0.6, 1.1, n) * (1.0 - 0.35 * s)
    verts, tris = strands(
        roots, direction, nrm, lengths, p["curl"], p["root_width"], 1, two_sided=False
    )
    per_strand = len(verts) // n
    return verts, tris, np.repeat(root_v, per_strand)


def split_triangles(tris: np.ndarray, weights: np.ndarray, parents: np.ndarray):
    """One linear (midpoint) split of ``tris`` ((T, 3) into vertices given as barycentric
    ``weights`` (V, 3) over skin vertices ``parents`` (V, 3)): the new vertices lie on the
    skin's own triangles.  Returns (tris (4T, 3), weights, parents)."""
    n = len(weights)
    edges = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    key = np.sort(edges, axis=1)
    uniq, inv = np.unique(key, axis=0, return_inverse=True)
    inv = inv.reshape(3, -1).T + n
    # A midpoint between two vertices of the same skin triangle: average their weights on
    # the union of their parents (both lie in one skin triangle, so the parents agree).
    a, b = uniq[:, 0], uniq[:, 1]
    par = parents[a]
    w = 0.5 * weights[a]
    for k in range(3):
        match = parents[b] == par[:, k : k + 1]
        w[:, k] += 0.5 * (weights[b] * match).sum(axis=1)
    ab, bc, ca = inv[:, 0], inv[:, 1], inv[:, 2]
    t0, t1, t2 = tris[:, 0], tris[:, 1], tris[:, 2]
    new = np.concatenate(
        [np.stack(x, 1) for x in ((t0, ab, ca), (ab, t1, bc), (ca, bc, t2), (ab, bc, ca))]
    )
    return new, np.vstack([weights, w]), np.vstack([parents, par])


def hairline_height(points: np.ndarray, eye_mid: np.ndarray, p: dict):
    """How far (mm) each point (N, 3) is above the hairline, and its azimuth (degrees from
    the front, about a vertical axis ``centre_behind_eyes`` mm behind the eyes' midpoint)."""
    rel = np.asarray(points) - eye_mid
    az = np.degrees(np.abs(np.arctan2(rel[:, 0], rel[:, 2] + p["centre_behind_eyes"])))
    return rel[:, 1] - np.interp(az, p["hairline_azimuth"], p["hairline_y"]), az


def covered_faces(skin: np.ndarray, faces: np.ndarray, eye_mid: np.ndarray, p: dict):
    """(M,) bool: the skin ``faces`` the haircut of :func:`hair_shell` always hides, those
    whose every corner is at least ``taper_mm`` above the hairline.  The shell stands at its
    full thickness over them, and its edge lies under the skin below the hairline, so the
    scalp there is closed in from every view (a render test checks it, byte for byte)."""
    above, _ = hairline_height(skin, eye_mid, p)
    return np.all(above[np.asarray(faces)] >= p["taper_mm"], axis=1)


def hair_shell(skin, faces, normals, eye_mid, p: dict, splits: int = 1):
    """The haircut: (vertices (V, 3), triangles (T, 3), skin parents (V, 3) and barycentric
    weights (V, 3) of each vertex, thickness per vertex (V,) mm).

    The scalp's own triangles are split ``splits`` times (midpoints, on the skin's planes), so
    the hairline, where the shell comes out of the skin, is a fine curve on hm08's coarse
    scalp."""

    above, _ = hairline_height(skin, eye_mid, p)
    # The shell reaches ``taper_mm`` below the hairline, where it is under the skin: its edge
    # is then the smooth curve where it comes out of the skin, not a row of faces.
    keep = faces[(above[faces] > -p["taper_mm"]).any(axis=1)]
    tris = np.arange(keep.size).reshape(-1, 3)
    parents = np.repeat(keep.reshape(-1, 1), 3, axis=1)
    parents[:, 1:] = np.roll(keep, -1, axis=1).reshape(-1, 1)
    parents[:, 2:] = np.roll(keep, -2, axis=1).reshape(-1, 1)
    weights = np.tile([1.0, 0.0, 0.0], (keep.size, 1))
    for _ in range(splits):
        tris, weights, parents = split_triangles(tris, weights, parents)
    # Merge the copies of each corner (the same skin vertex with weight 1).
    key = np.round(np.einsum("vk,vkd->vd", weights, skin[parents]), 6)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    tris, weights, parents = inverse.ravel()[tris], weights[first], parents[first]
    base = np.einsum("vk,vkd->vd", weights, skin[parents])
    nrm = np.einsum("vk,vkd->vd", weights, normals[parents])
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    above, az = hairline_height(base, eye_mid, p)
    side = np.clip((az - 30.0) / 60.0, 0.0, 1.0)
    full = p["thickness"] + (p["side_thickness"] - p["thickness"]) * side
    t = np.clip((above + p["taper_mm"]) / (2.0 * p["taper_mm"]), 0.0, 1.0)
    thick = -0.8 + (full + 0.8) * (3 * t**2 - 2 * t**3)
    return base + nrm * thick[:, None], tris.astype(np.int64), parents, weights, thick
