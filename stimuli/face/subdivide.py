"""Catmull-Clark subdivision of a quad mesh, with boundary rules (Catmull & Clark 1978).

One step turns each quad into four and returns a sparse operator ``S`` (new vertices x old
vertices), so positions and any per-vertex attribute (colours, masks, weights) are subdivided
alike: ``new = S @ old``.  The old vertices keep their indices (they come first, then one
point per edge, then one per face), so a rig defined by vertex index on the coarse mesh still
names the same places.

Rules (Catmull & Clark 1978; boundary rules as in DeRose, Kass & Truong 1998):

* face point: the mean of the quad's corners;
* interior edge point: the mean of its two ends and the two adjacent face points;
* boundary edge point: the edge's midpoint;
* interior vertex of valence n: ``(Q + 2 R + (n - 3) P) / n`` with Q the mean of the adjacent
  face points and R the mean of the adjacent edges' midpoints;
* boundary vertex: ``3/4 P + 1/8 (b0 + b1)`` with b0, b1 its two boundary neighbours (the
  boundary is refined as a cubic B-spline, so the mouth opening and a cut stay smooth curves);
  a vertex on more than two boundary edges, or a ``corner``, stays where it is.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix, csr_matrix


def catmull_clark(quads: np.ndarray, n_vertices: int) -> tuple[csr_matrix, np.ndarray]:
    """One Catmull-Clark step on ``quads`` ((M, 4) int64).

    Returns
    -------
    S : (n_vertices + n_edges + M, n_vertices) csr_matrix, the subdivision operator.
    new_quads : (4 M, 4) int64, counter-clockwise as the input.
    """
    quads = np.asarray(quads, dtype=np.int64)
    m = len(quads)
    a = quads.reshape(-1)
    b = np.roll(quads, -1, axis=1).reshape(-1)
    key = np.minimum(a, b) * n_vertices + np.maximum(a, b)
    uniq, edge_of = np.unique(key, return_inverse=True)
    n_e = len(uniq)
    e0, e1 = uniq // n_vertices, uniq % n_vertices
    face_of_half = np.repeat(np.arange(m), 4)
    edge_faces = np.bincount(edge_of, minlength=n_e)
    boundary = edge_faces == 1
    base_e, base_f = n_vertices, n_vertices + n_e
    rows, cols, vals = [], [], []

    def add(r, c, v):
        rows.append(np.asarray(r).ravel())
        cols.append(np.asarray(c).ravel())
        vals.append(np.broadcast_to(np.asarray(v, dtype=np.float64), np.shape(r)).ravel())

    # Face points.
    f_rows = base_f + np.repeat(np.arange(m), 4)
    add(f_rows, quads.reshape(-1), 0.25)
    # Edge points: ends 1/4 each plus each adjacent face's corners 1/16 (interior), or ends
    # 1/2 (boundary).
    w_end = np.where(boundary, 0.5, 0.25)
    add(base_e + np.arange(n_e), e0, w_end)
    add(base_e + np.arange(n_e), e1, w_end)
    interior_half = ~boundary[edge_of]
    hr = base_e + edge_of[interior_half]
    hf = quads[face_of_half[interior_half]]
    add(np.repeat(hr, 4), hf.reshape(-1), 1.0 / 16.0)
    # Vertex points.
    valence = np.bincount(np.concatenate([e0, e1]), minlength=n_vertices).astype(np.float64)
    b_count = np.bincount(
        np.concatenate([e0[boundary], e1[boundary]]), minlength=n_vertices
    ).astype(np.float64)
    on_boundary = b_count > 0
    inner = ~on_boundary
    n = np.maximum(valence, 1.0)
    # Interior: Q/n + 2R/n + (n-3)P/n, Q = mean of face points (each 1/4 of 4 corners),
    # R = mean of edge midpoints.
    faces_per_vertex = np.bincount(a, minlength=n_vertices).astype(np.float64)
    corner_v = a
    sel = inner[corner_v]
    add(
        corner_v[sel].repeat(4),
        quads[face_of_half[sel]].reshape(-1),
        (0.25 / (faces_per_vertex[corner_v[sel]] * n[corner_v[sel]])).repeat(4),
    )
    for ends, others in ((e0, e1), (e1, e0)):
        sel_e = inner[ends]
        v = ends[sel_e]
        add(v, v, 1.0 / (valence[v] * n[v]))
        add(v, others[sel_e], 1.0 / (valence[v] * n[v]))
    add(np.flatnonzero(inner), np.flatnonzero(inner), (n[inner] - 3.0) / n[inner])
    # Boundary vertices: 3/4 P + 1/8 each boundary neighbour; fixed where not a simple curve.
    smooth_b = on_boundary & (b_count == 2)
    fixed = on_boundary & ~smooth_b
    add(np.flatnonzero(smooth_b), np.flatnonzero(smooth_b), 0.75)
    for ends, others in ((e0, e1), (e1, e0)):
        sel_e = boundary & smooth_b[ends]
        add(ends[sel_e], others[sel_e], 0.125)
    add(np.flatnonzero(fixed), np.flatnonzero(fixed), 1.0)
    n_new = n_vertices + n_e + m
    s = coo_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
        shape=(n_new, n_vertices),
    ).tocsr()
    # New quads: corner, edge point after it, face point, edge point before it.
    e_after = base_e + edge_of.reshape(m, 4)
    e_before = np.roll(e_after, 1, axis=1)
    fp = (base_f + np.arange(m))[:, None].repeat(4, axis=1)
    new = np.stack([quads, e_after, fp, e_before], axis=2).reshape(-1, 4)
    return s, new
