"""Per-frame CPU work on vertex data for the renderer (no OpenGL here): smooth normals, and
the screen tiles the drawn triangles can touch."""

from __future__ import annotations

import numpy as np


def normal_topology(faces, n_vertices: int, drawn) -> tuple[tuple, object]:
    """``(corners, operator)`` for :func:`vertex_block`: the three corner index arrays and
    the sparse ``(n_vertices, F)`` incidence matrix of the faces around the vertices of the
    ``drawn`` triangles (normals are needed only there), in their original order, so those
    normals are the full mesh's, bit for bit."""
    from scipy.sparse import csr_matrix

    faces = np.asarray(faces, dtype=np.intp)
    used = np.zeros(n_vertices, dtype=bool)
    used[np.asarray(drawn, dtype=np.intp).reshape(-1)] = True
    faces = faces[used[faces].any(axis=1)]
    op = csr_matrix(
        (np.ones(faces.size, np.float32), (faces.reshape(-1), np.repeat(np.arange(len(faces)), 3))),
        shape=(n_vertices, len(faces)),
    )
    return (faces[:, 0].copy(), faces[:, 1].copy(), faces[:, 2].copy()), op


def vertex_block(positions: np.ndarray, corners, operator) -> np.ndarray:
    """``(N, 6)`` float32: each vertex's position (mm) and unit normal, interleaved as the
    renderer's vertex buffer holds them.  Normals are area-weighted face normals summed at
    the corners (``operator``, a sparse vertex x face incidence matrix), one axis at a time:
    gathering and summing single columns is about twice as fast as (F, 3) rows."""
    v = np.asarray(positions, dtype=np.float32)
    x, y, z = (np.ascontiguousarray(v[:, k]) for k in range(3))
    a, b, c = corners
    xa, ya, za = x[a], y[a], z[a]
    ex1, ey1, ez1 = x[b] - xa, y[b] - ya, z[b] - za
    ex2, ey2, ez2 = x[c] - xa, y[c] - ya, z[c] - za
    nx = operator @ (ey1 * ez2 - ez1 * ey2)
    ny = operator @ (ez1 * ex2 - ex1 * ez2)
    nz = operator @ (ex1 * ey2 - ey1 * ex2)
    length = np.sqrt(nx * nx + ny * ny + nz * nz)
    length[length == 0] = 1.0
    block = np.empty((len(v), 6), np.float32)
    block[:, 0], block[:, 1], block[:, 2] = x, y, z
    block[:, 3], block[:, 4], block[:, 5] = nx / length, ny / length, nz / length
    return block


def _project(view_proj: np.ndarray, positions: np.ndarray, size):
    """Pixel coordinates ``(x, y)`` (float32, row 0 at the bottom) of ``positions`` (N, 3)
    mm in a ``size`` (w, h) image, or None when any point lies behind the camera."""
    w, h = size
    m = np.asarray(view_proj, dtype=np.float64)[[0, 1, 3]].astype(np.float32)
    clip = np.ascontiguousarray(positions, dtype=np.float32) @ m[:, :3].T + m[:, 3]
    if len(clip) and not np.all(clip[:, 2] > 1e-6):
        return None
    return (clip[:, 0] / clip[:, 2] * 0.5 + 0.5) * w, (clip[:, 1] / clip[:, 2] * 0.5 + 0.5) * h


def tile_clusters(view_proj: np.ndarray, positions: np.ndarray, faces: np.ndarray, size,
                  tile: int) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Groups of triangles for :func:`tile_cover`: the triangles ``faces`` (F, 3) whose
    centres project into the same tile at ``positions`` (N, 3) mm (the rest pose), each group
    given by its corners.  Returns ``(vertices, starts)``: the corner indices (intp) of every
    group, one group after another, and where each group starts in them."""
    w, h = size
    faces = np.asarray(faces, dtype=np.intp).reshape(-1, 3)
    xy = _project(view_proj, positions, size)
    if xy is None:  # behind the camera at rest: one group (a box around everything)
        xy = (np.zeros(len(positions), np.float32),) * 2
    nx, ny = -(-w // tile), -(-h // tile)
    cx, cy = (p[faces].mean(axis=1) if len(faces) else np.zeros(0) for p in xy)
    key = (np.clip(cy // tile, 0, ny - 1) * nx + np.clip(cx // tile, 0, nx - 1)).astype(np.intp)
    pairs = np.unique(np.repeat(key, 3) * len(positions) + faces.reshape(-1))
    group, vertices = np.divmod(pairs, max(len(positions), 1))
    starts = np.flatnonzero(np.r_[True, group[1:] != group[:-1]]) if len(group) else group
    return vertices.astype(np.intp), starts.astype(np.intp)


def tile_cover(view_proj: np.ndarray, positions: np.ndarray, clusters, size,
               tile: int) -> np.ndarray | None:  # fmt: skip
    """The output tiles the triangles of ``clusters`` (:func:`tile_clusters`) on
    ``positions`` (N, 3) mm can touch: ``(ceil(h / tile), ceil(w / tile))`` bool, row 0 at
    the bottom (OpenGL window coordinates), each tile ``tile`` x ``tile`` pixels of the
    ``size`` (w, h) image.  A triangle touches only pixels inside the bounding box of its
    projected corners, so inside the box of its group's corners; the boxes are taken with one
    pixel of margin on every side.  None when any point lies behind the camera (then every
    tile may be touched)."""
    w, h = size
    nx, ny = -(-w // tile), -(-h // tile)
    vertices, starts = clusters
    if len(starts) == 0:
        return np.zeros((ny, nx), dtype=bool)
    xy = _project(view_proj, positions, size)
    if xy is None:
        return None
    ranges = []
    for p, n in zip(xy, size, strict=True):
        p = p[vertices]
        lo = np.clip(np.floor(np.minimum.reduceat(p, starts)) - 1, 0, n).astype(np.intp)
        hi = np.clip(np.ceil(np.maximum.reduceat(p, starts)) + 1, 0, n).astype(np.intp)
        ranges.append((lo, hi))  # pixels [lo, hi)
    (x0, x1), (y0, y1) = ranges
    seen = (x1 > x0) & (y1 > y0)
    tx0, tx1 = x0[seen] // tile, (x1[seen] - 1) // tile + 1  # tiles [t0, t1)
    ty0, ty1 = y0[seen] // tile, (y1[seen] - 1) // tile + 1
    # Mark every box at once: +1/-1 at its corners of a difference grid, then summed along
    # both axes, a tile is covered where the sum is positive.
    stride = nx + 1
    diff = np.zeros((ny + 1) * stride, dtype=np.int64)
    for ty, tx, sign in ((ty0, tx0, 1), (ty0, tx1, -1), (ty1, tx0, -1), (ty1, tx1, 1)):
        diff += sign * np.bincount(ty * stride + tx, minlength=len(diff))
    return diff.reshape(ny + 1, stride).cumsum(axis=0).cumsum(axis=1)[:ny, :nx] > 0


def cover_quads(cover: np.ndarray | None, tile: int, size) -> np.ndarray:
    """Two triangles per run of covered tiles along each row of ``cover`` (from
    :func:`tile_cover`; None: the whole image), ``(K * 6, 2)`` float32 normalised device
    coordinates of the *output*, whose rows are flipped (the resolve writes row 0 at the
    top), clipped to ``size`` (w, h)."""
    w, h = size
    if cover is None:
        cover = np.ones((-(-h // tile), -(-w // tile)), dtype=bool)
    padded = np.zeros((cover.shape[0], cover.shape[1] + 2), dtype=np.int8)
    padded[:, 1:-1] = cover
    step = np.diff(padded, axis=1)
    rows, starts = np.nonzero(step == 1)
    _, ends = np.nonzero(step == -1)
    x0 = starts * tile
    x1 = np.minimum(ends * tile, w)
    y0 = h - np.minimum((rows + 1) * tile, h)  # flipped: source row r -> output h - r
    y1 = h - rows * tile
    nx0, nx1 = 2.0 * x0 / w - 1.0, 2.0 * x1 / w - 1.0
    ny0, ny1 = 2.0 * y0 / h - 1.0, 2.0 * y1 / h - 1.0
    corners = [(nx0, ny0), (nx1, ny0), (nx1, ny1), (nx0, ny0), (nx1, ny1), (nx0, ny1)]
    quads = np.stack([np.stack(c, axis=-1) for c in corners], axis=1)  # (K, 6, 2)
    return np.ascontiguousarray(quads.reshape(-1, 2), dtype=np.float32)
