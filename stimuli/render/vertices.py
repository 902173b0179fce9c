"""Per-frame CPU work on vertex data for the renderer (no OpenGL here): smooth normals, and
the screen rectangle the drawn parts can cover."""

from __future__ import annotations

import math

import numpy as np


def normals(positions: np.ndarray, corners, operator) -> np.ndarray:
    """``(N, 3)`` float32 unit vertex normals: area-weighted face normals summed at the
    corners (``operator``, a sparse vertex x face incidence matrix).  Coordinates are gathered
    one axis at a time, which is several times faster than gathering (N, 3) rows."""
    v = np.asarray(positions, dtype=np.float32)
    x, y, z = (np.ascontiguousarray(v[:, k]) for k in range(3))
    a, b, c = corners
    ex1, ey1, ez1 = x[b] - x[a], y[b] - y[a], z[b] - z[a]
    ex2, ey2, ez2 = x[c] - x[a], y[c] - y[a], z[c] - z[a]
    fn = np.empty((len(a), 3), np.float32)
    fn[:, 0] = ey1 * ez2 - ez1 * ey2
    fn[:, 1] = ez1 * ex2 - ex1 * ez2
    fn[:, 2] = ex1 * ey2 - ey1 * ex2
    n = operator @ fn
    length = np.sqrt(np.einsum("ij,ij->i", n, n))
    n /= np.where(length > 0, length, 1.0)[:, None]
    return n


def screen_rect(view_proj: np.ndarray, lo, hi, size) -> tuple[int, int, int, int]:
    """The pixels (``x, y, width, height``, OpenGL window coordinates: row 0 at the bottom)
    that anything inside the box ``lo``..``hi`` (mm, 3 each) can touch, a pixel of margin on
    every side, clipped to ``size``; the whole image when the box reaches behind the camera.

    The eight corners of the box are projected: a point inside a box projects inside the
    hull of the box's projected corners when all of them lie in front of the camera."""
    w, h = size
    corners = np.array(
        [[x, y, z, 1.0] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )
    clip = corners @ np.asarray(view_proj, dtype=np.float64).T
    if not np.all(clip[:, 3] > 1e-6):
        return 0, 0, w, h
    ndc = clip[:, :2] / clip[:, 3:4]
    px = (ndc[:, 0] * 0.5 + 0.5) * w
    py = (ndc[:, 1] * 0.5 + 0.5) * h
    x0 = max(0, math.floor(px.min()) - 1)
    y0 = max(0, math.floor(py.min()) - 1)
    x1 = min(w, math.ceil(px.max()) + 1)
    y1 = min(h, math.ceil(py.max()) + 1)
    if x1 <= x0 or y1 <= y0:
        return 0, 0, 0, 0
    return x0, y0, x1 - x0, y1 - y0
