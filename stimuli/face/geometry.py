"""Mesh checks: triangle-triangle intersections, boundary loops, region selection.

:func:`intersecting_pairs` finds pairs of triangles that cut through each other.  Two
triangles that are not coplanar intersect exactly when an edge of one passes through the
interior of the other, so every candidate pair (bounding spheres overlapping) is tested with
six vectorised segment-triangle tests (Moller-Trumbore).  Triangles that share a vertex, or a
vertex position (the two lips' contours coincide at rest), are neighbours, not intersections;
contacts within ``tolerance`` of an edge (lips that touch) do not count either.
"""

from __future__ import annotations

import numpy as np


def _segment_hits(p0, p1, a, b, c, eps):
    """(M,) bool: segment p0-p1 passes through the interior of triangle a-b-c (per row)."""
    d = p1 - p0
    e1, e2 = b - a, c - a
    h = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, h)
    ok = np.abs(det) > 1e-12
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = p0 - a
    u = np.einsum("ij,ij->i", s, h) * inv
    q = np.cross(s, e1)
    v = np.einsum("ij,ij->i", d, q) * inv
    t = np.einsum("ij,ij->i", e2, q) * inv
    # Tolerances relative to each triangle's size and the segment's length.
    return ok & (u > eps) & (v > eps) & (u + v < 1 - eps) & (t > eps) & (t < 1 - eps)


def intersecting_pairs(
    vertices: np.ndarray, faces: np.ndarray, tolerance: float = 1e-6
) -> np.ndarray:
    """(K, 2) indices of face pairs that intersect (each pair once, i < j).

    ``tolerance`` is in barycentric / segment-parameter units (a fraction of the triangle).
    """
    from scipy.spatial import cKDTree

    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    if len(f) < 2:
        return np.zeros((0, 2), dtype=np.int64)
    # Weld by position (for adjacency only): coincident vertices count as one.
    r = np.round(v, 9)
    order = np.lexsort(r.T[::-1])
    new = np.ones(len(r), dtype=bool)
    new[1:] = np.any(r[order[1:]] != r[order[:-1]], axis=1)
    weld = np.empty(len(r), dtype=np.int64)
    weld[order] = np.cumsum(new) - 1
    fw = weld[f]
    tri = v[f]
    centre = tri.mean(axis=1)
    radius = np.linalg.norm(tri - centre[:, None, :], axis=2).max(axis=1)
    # Candidate pairs: bounding spheres that overlap.  Triangles are binned by radius
    # (doubling classes) and each pair of classes is searched with the sum of its largest
    # radii, so a few large triangles do not inflate the search for all the small ones.
    r_min = max(float(radius.min()), 1e-6)
    cls = np.floor(np.log2(np.maximum(radius, r_min) / r_min)).astype(int)
    groups = [(np.flatnonzero(cls == c), r_min * 2.0 ** (c + 1)) for c in np.unique(cls)]
    trees = [(idx, rmax, cKDTree(centre[idx])) for idx, rmax in groups]
    cand = []
    for a, (ia, ra, ta) in enumerate(trees):
        for ib, rb, tb in trees[a:]:
            if ia is ib:
                pp = ta.query_pairs(ra + rb, output_type="ndarray")
                if pp.size:
                    cand.append(np.stack([ia[pp[:, 0]], ia[pp[:, 1]]], -1))
            else:
                sm = ta.sparse_distance_matrix(tb, ra + rb, output_type="ndarray")
                if sm.size:
                    cand.append(np.stack([ia[sm["i"]], ib[sm["j"]]], -1))
    if not cand:
        return np.zeros((0, 2), dtype=np.int64)
    both = np.vstack(cand)
    i, j = np.minimum(both[:, 0], both[:, 1]), np.maximum(both[:, 0], both[:, 1])
    near = np.linalg.norm(centre[i] - centre[j], axis=1) <= radius[i] + radius[j]
    i, j = i[near], j[near]
    shared = np.zeros(len(i), dtype=bool)
    for a in range(3):
        for b in range(3):
            shared |= fw[i, a] == fw[j, b]
    i, j = i[~shared], j[~shared]
    # Cheap rejections first: bounding boxes apart, or one triangle wholly on one side of the
    # other's plane (Moller 1997).
    lo, hi = tri.min(axis=1), tri.max(axis=1)
    keep = np.all((lo[i] <= hi[j]) & (lo[j] <= hi[i]), axis=1)
    i, j = i[keep], j[keep]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])

    def straddles(p_, q_):
        side = np.einsum("mkj,mj->mk", tri[q_] - tri[p_][:, :1, :], normal[p_])
        scale = np.linalg.norm(normal[p_], axis=1)[:, None] * 1e-9
        return ~(np.all(side > scale, axis=1) | np.all(side < -scale, axis=1))

    keep = straddles(i, j)
    i, j = i[keep], j[keep]
    keep = straddles(j, i)
    i, j = i[keep], j[keep]
    hit = np.zeros(len(i), dtype=bool)
    ti, tj = tri[i], tri[j]
    for k in range(3):
        a0, a1 = ti[:, k], ti[:, (k + 1) % 3]
        hit |= _segment_hits(a0, a1, tj[:, 0], tj[:, 1], tj[:, 2], tolerance)
        b0, b1 = tj[:, k], tj[:, (k + 1) % 3]
        hit |= _segment_hits(b0, b1, ti[:, 0], ti[:, 1], ti[:, 2], tolerance)
    return np.stack([i[hit], j[hit]], -1)


def combine(
    parts: dict[str, tuple[np.ndarray, np.ndarray]],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One mesh from several: (vertices, faces, part index of each face)."""
    verts, faces, owner = [], [], []
    offset = 0
    for k, (v, f) in enumerate(parts.values()):
        verts.append(v)
        faces.append(f + offset)
        owner.append(np.full(len(f), k))
        offset += len(v)
    return np.vstack(verts), np.vstack(faces), np.concatenate(owner)


def faces_in_box(vertices: np.ndarray, faces: np.ndarray, lo, hi) -> np.ndarray:
    """Faces whose vertices all lie inside the box lo..hi."""
    inside = np.all((vertices >= lo) & (vertices <= hi), axis=1)
    return faces[inside[faces].all(axis=1)]


def boundary_loops(faces: np.ndarray) -> list[np.ndarray]:
    """The mesh's boundary loops (vertex index cycles), longest first.

    A boundary edge belongs to one face only; loops are followed along boundary edges.
    """
    f = np.asarray(faces, dtype=np.int64)
    edges = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    key = np.sort(edges, axis=1)
    _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    boundary = edges[counts[inverse.reshape(-1)] == 1]
    nxt: dict[int, list[int]] = {}
    for a, b in boundary:
        nxt.setdefault(int(a), []).append(int(b))
    loops, seen = [], set()
    for start in list(nxt):
        if start in seen:
            continue
        loop, cur = [start], start
        seen.add(start)
        while True:
            options = [n for n in nxt.get(cur, []) if n not in seen or n == start]
            if not options:
                break
            cur = options[0]
            if cur == start:
                break
            loop.append(cur)
            seen.add(cur)
        if len(loop) >= 3:
            loops.append(np.asarray(loop, dtype=np.int64))
    return sorted(loops, key=len, reverse=True)


def _closest_distance(q, a, b, c) -> np.ndarray:
    """Distance from q to triangle a-b-c for every broadcast pair of their leading axes
    (last axis: xyz, mm); exact, Ericson's closest-point regions."""
    ab, ac, ap = b - a, c - a, q - a
    d1, d2 = np.sum(ab * ap, -1), np.sum(ac * ap, -1)
    bp = q - b
    d3, d4 = np.sum(ab * bp, -1), np.sum(ac * bp, -1)
    cp = q - c
    d5, d6 = np.sum(ab * cp, -1), np.sum(ac * cp, -1)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = 1.0 / (va + vb + vc)
        v = vb * denom
        w = vc * denom
        closest = a + ab * v[..., None] + ac * w[..., None]  # interior
        t_ab = np.clip(d1 / (d1 - d3), 0, 1)
        t_ac = np.clip(d2 / (d2 - d6), 0, 1)
        t_bc = np.clip((d4 - d3) / ((d4 - d3) + (d5 - d6)), 0, 1)
    edge_ab = a + ab * t_ab[..., None]
    edge_ac = a + ac * t_ac[..., None]
    edge_bc = b + (c - b) * t_bc[..., None]
    cand = [closest, edge_ab, edge_ac, edge_bc, a + 0 * q, b + 0 * q, c + 0 * q]
    inside = (va >= 0) & (vb >= 0) & (vc >= 0)
    dist = [np.where(inside, np.linalg.norm(q - closest, axis=-1), np.inf)]
    dist += [np.linalg.norm(q - e, axis=-1) for e in cand[1:]]
    return np.min(np.stack(dist, 0), axis=0)


def point_triangle_distance(
    points: np.ndarray, vertices: np.ndarray, faces: np.ndarray
) -> np.ndarray:
    """(M,) distance from each point to the nearest triangle of the mesh, mm (brute force over
    every point-triangle pair; exact, Ericson's closest-point regions)."""
    p = np.asarray(points, dtype=np.float64)
    tri = np.asarray(vertices, dtype=np.float64)[np.asarray(faces)]
    out = np.full(len(p), np.inf)
    a, b, c = tri[None, :, 0], tri[None, :, 1], tri[None, :, 2]
    for k in range(0, len(p), 64):
        q = p[k : k + 64][:, None, :]  # (m, 1, 3)
        out[k : k + 64] = np.min(_closest_distance(q, a, b, c), axis=1)
    return out


def min_point_triangle_distance(
    points: np.ndarray, vertices: np.ndarray, faces: np.ndarray
) -> float:
    """The smallest distance from any of ``points`` (M, 3) mm to the mesh's surface, mm.

    Exactly ``point_triangle_distance(points, vertices, faces).min()`` (the same pairs give
    the same floating-point values), but only pairs that can hold the minimum are measured:

    1. an upper bound U: the distance to the nearest mesh vertex, of the 64 points nearest
       the mesh's bounding box, then of every point no farther than that from the box;
    2. candidate pairs: points no farther than U from that box, with the triangles whose
       centroids lie within U + (largest centroid-to-vertex radius) of them (KD-trees);
    3. each pair's lower bound, the larger of |p - centroid| - radius and the distance to the
       triangle's own bounding box; pairs are measured exactly in order of that bound, until
       the next bound exceeds the smallest distance found (which is then the minimum).
    """
    from scipy.spatial import cKDTree

    p = np.asarray(points, dtype=np.float64)
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    if len(p) == 0 or len(f) == 0:
        raise ValueError("min_point_triangle_distance needs at least one point and one triangle")
    tri = v[f]
    centre = tri.mean(axis=1)
    radius = np.linalg.norm(tri - centre[:, None, :], axis=2).max(axis=1)
    lo, hi = tri.min(axis=(0, 1)), tri.max(axis=(0, 1))
    box = np.linalg.norm(np.maximum(lo - p, 0.0) + np.maximum(p - hi, 0.0), axis=1)
    vertex_tree = cKDTree(v[np.unique(f)])
    first = np.argsort(box, kind="stable")[:64]
    upper = float(vertex_tree.query(p[first])[0].min())
    cand = np.flatnonzero(box <= upper * (1 + 1e-9) + 1e-9)
    upper = min(upper, float(vertex_tree.query(p[cand])[0].min()))
    slack = 1e-9 * (1.0 + upper)  # the bounds are compared in floating point
    cand = cand[box[cand] <= upper + slack]
    pairs = cKDTree(p[cand]).sparse_distance_matrix(
        cKDTree(centre), upper + float(radius.max()) + slack, output_type="ndarray"
    )
    pi, ti = cand[pairs["i"]], pairs["j"].astype(np.int64)
    t_lo, t_hi, q = tri[ti].min(axis=1), tri[ti].max(axis=1), p[pi]
    gap = np.linalg.norm(np.maximum(t_lo - q, 0.0) + np.maximum(q - t_hi, 0.0), axis=1)
    bound = np.maximum(pairs["v"] - radius[ti], gap)
    keep = np.flatnonzero(bound <= upper + slack)
    order = keep[np.argsort(bound[keep], kind="stable")]
    best = np.inf
    for k in range(0, len(order), 256):
        if bound[order[k]] > min(best, upper) + slack:
            break
        sel = order[k : k + 256]
        d = _closest_distance(p[pi[sel]], tri[ti[sel], 0], tri[ti[sel], 1], tri[ti[sel], 2])
        best = min(best, float(d.min()))
    return best
