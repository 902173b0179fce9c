"""Per-frame CPU work on vertex data for the renderer (no OpenGL here): smooth normals, and
the screen rectangle the drawn parts can touch."""

from __future__ import annotations

import math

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


def ndc_bounds(view_proj: np.ndarray, positions: np.ndarray):
    """``(x_min, x_max, y_min, y_max)`` of ``positions`` (N, 3) mm in normalised device
    coordinates, or None when any point lies behind the camera (then nothing is bounded).
    A triangle projects inside the hull of its projected corners, so these bound every pixel
    the triangles on these vertices can touch."""
    # float32 is ample: its rounding moves a point by well under a thousandth of a pixel,
    # and the rectangle has a pixel of margin.
    m = np.asarray(view_proj, dtype=np.float64)[[0, 1, 3]].astype(np.float32)
    p = np.ascontiguousarray(positions, dtype=np.float32)
    clip = p @ m[:, :3].T + m[:, 3]
    w = clip[:, 2]
    if len(w) == 0 or not np.all(w > 1e-6):
        return None
    x, y = clip[:, 0] / w, clip[:, 1] / w
    return float(x.min()), float(x.max()), float(y.min()), float(y.max())


def pixel_rect(bounds, size) -> tuple[int, int, int, int]:
    """The pixels (``x, y, width, height``, OpenGL window coordinates: row 0 at the bottom)
    inside NDC ``bounds`` (from :func:`ndc_bounds`; None: the whole image), one pixel of
    margin on every side, clipped to ``size``."""
    w, h = size
    if bounds is None:
        return 0, 0, w, h
    x_lo, x_hi, y_lo, y_hi = bounds
    x0 = max(0, math.floor((x_lo * 0.5 + 0.5) * w) - 1)
    x1 = min(w, math.ceil((x_hi * 0.5 + 0.5) * w) + 1)
    y0 = max(0, math.floor((y_lo * 0.5 + 0.5) * h) - 1)
    y1 = min(h, math.ceil((y_hi * 0.5 + 0.5) * h) + 1)
    if x1 <= x0 or y1 <= y0:
        return 0, 0, 0, 0
    return x0, y0, x1 - x0, y1 - y0
