"""MakeHuman shape targets: sparse vertex offsets, ``index dx dy dz`` per line.

A target file (plain, or gzip-compressed ``.target.gz``) lists the vertices it moves, one per
line, as the vertex index and its offset in the base mesh's units (decimetres); ``#`` starts
a comment.  Applying a target with weight w adds w times the offsets.  :func:`harmonic_fill`
replaces the offsets of a region by the smooth interpolation of its surroundings' (the human
head uses it on the inner lips, whose target offsets assume the mouth bag lipstim removes).
"""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np

from visemes.errors import LipstimError


def read_target(path: str | Path, n_vertices: int) -> tuple[np.ndarray, np.ndarray]:
    """``(indices (K,) int64, offsets (K, 3) float64 in mesh units)`` of one target file.

    Raises :class:`LipstimError` naming the file and line for a malformed line or an index
    outside ``0..n_vertices-1``.
    """
    path = Path(path)
    opener = gzip.open if path.name.endswith(".gz") else open
    idx, off = [], []
    with opener(path, "rt", encoding="utf-8") as fh:
        for lineno, line in enumerate(fh, 1):
            line = line.split("#", 1)[0].strip()
            if not line:
                continue
            parts = line.split()
            try:
                if len(parts) != 4:
                    raise ValueError(f"{len(parts)} fields, expected 4")
                i = int(parts[0])
                d = [float(x) for x in parts[1:]]
            except ValueError as exc:
                raise LipstimError(f"{path}:{lineno}: not 'index dx dy dz' ({exc})") from None
            if not 0 <= i < n_vertices or not np.all(np.isfinite(d)):
                raise LipstimError(
                    f"{path}:{lineno}: vertex {i} is outside the mesh's 0..{n_vertices - 1} "
                    "or an offset is not finite"
                )
            idx.append(i)
            off.append(d)
    return np.asarray(idx, dtype=np.int64), np.asarray(off, dtype=np.float64).reshape(-1, 3)


def apply_targets(vertices: np.ndarray, targets) -> np.ndarray:
    """``vertices + sum(w * offsets)`` for ``targets``, an iterable of (indices, offsets, w)."""
    out = np.array(vertices, dtype=np.float64, copy=True)
    for idx, off, w in targets:
        np.add.at(out, idx, w * off)
    return out


def ring_distance(quads: np.ndarray, n_vertices: int, seeds, max_rings: int) -> np.ndarray:
    """(n_vertices,) int64: each vertex's distance in edges from ``seeds`` over the quads'
    edges, up to ``max_rings`` (-1 beyond, or where unreachable)."""
    a = _adjacency(quads, n_vertices)
    out = np.full(n_vertices, -1, dtype=np.int64)
    frontier = np.unique(np.asarray(seeds, dtype=np.int64))
    out[frontier] = 0
    for d in range(1, max_rings + 1):
        if not frontier.size:
            break
        near = np.unique(
            np.concatenate([a.indices[a.indptr[v] : a.indptr[v + 1]] for v in frontier])
        )
        frontier = near[out[near] < 0]
        out[frontier] = d
    return out


def harmonic_fill(offsets: np.ndarray, quads: np.ndarray, free: np.ndarray) -> np.ndarray:
    """``offsets`` (N, 3) with the ``free`` vertices' replaced by the harmonic interpolation of
    the others' (each free vertex the mean of its edge neighbours: a sparse linear solve),
    so a free region moves smoothly with its surroundings."""
    import scipy.sparse as sp
    from scipy.sparse.linalg import spsolve

    n = len(offsets)
    a = _adjacency(quads, n)
    lap = sp.diags(np.asarray(a.sum(axis=1)).ravel()) - a
    f, b = np.flatnonzero(free), np.flatnonzero(~free)
    out = np.array(offsets, dtype=np.float64, copy=True)
    if f.size:
        lff, lfb = lap[f][:, f].tocsc(), lap[f][:, b]
        out[f] = np.column_stack([spsolve(lff, -lfb @ out[b, k]) for k in range(3)])
    return out


def _adjacency(quads: np.ndarray, n: int):
    """The symmetric 0/1 vertex adjacency (CSR) of a quad mesh's edges."""
    import scipy.sparse as sp

    q = np.asarray(quads, dtype=np.int64)
    i = np.concatenate([q[:, k] for k in range(4)])
    j = np.concatenate([q[:, (k + 1) % 4] for k in range(4)])
    a = sp.coo_matrix((np.ones(i.size), (i, j)), shape=(n, n)).tocsr()
    return ((a + a.T) > 0).astype(np.float64).tocsr()
