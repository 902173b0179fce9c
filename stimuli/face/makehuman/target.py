"""MakeHuman shape targets: sparse vertex offsets, ``index dx dy dz`` per line.

A target file (plain, or gzip-compressed ``.target.gz``) lists the vertices it moves, one per
line, as the vertex index and its offset in the base mesh's units (decimetres); ``#`` starts
a comment.  Applying a target with weight w adds w times the offsets.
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
