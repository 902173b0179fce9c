"""One renderable part of a face: vertices, triangles, per-vertex colour and a material."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Part:
    """A triangle mesh part.

    Attributes
    ----------
    name : str
        ``skin``, ``eyes``, ``teeth_upper`` ...
    vertices : (N, 3) float64, mm, the rest pose.
    faces : (M, 3) int64, counter-clockwise seen from the visible side.
    colours : (N, 3) float64, linear-light RGB in [0, 1].
    material : dict
        ``roughness`` and ``metallic`` in [0, 1].
    lips : (N,) float64 in [0, 1], or None
        How much each vertex is lip (the red lip and its wet inner lining), for the renderer's
        lips material.  None: not known (the renderer then infers it from the colours).
    covered : (M,) bool, or None
        Faces another part always hides from every view (the scalp under a haircut): the
        renderer's reduced level of detail does not draw them.  None: none.
    """

    name: str
    vertices: np.ndarray
    faces: np.ndarray
    colours: np.ndarray
    material: dict
    lips: np.ndarray | None = None
    covered: np.ndarray | None = None


def vertex_normals_operator(n_vertices: int, faces: np.ndarray):
    """A sparse ``(N, M)`` matrix summing each face's (area-weighted) normal onto its corners.

    ``normals = op @ face_normals`` then normalising gives smooth vertex normals; the
    operator depends only on topology, so it is built once per part.
    """
    from scipy.sparse import csr_matrix

    rows = faces.reshape(-1)
    cols = np.repeat(np.arange(len(faces)), 3)
    return csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n_vertices, len(faces)))


def vertex_normals(vertices: np.ndarray, faces: np.ndarray, operator) -> np.ndarray:
    """``(N, 3)`` float32 unit vertex normals of ``vertices`` (area-weighted face normals)."""
    v = vertices
    fn = np.cross(v[faces[:, 1]] - v[faces[:, 0]], v[faces[:, 2]] - v[faces[:, 0]])
    n = operator @ fn
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return (n / np.where(length > 0, length, 1.0)).astype(np.float32)
