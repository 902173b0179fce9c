"""Cutting lipstim's head out of the hm08 body: head and shoulders, the mouth opened.

* **Mouth.**  hm08's lips curl inward into a closed mouth bag.  The inner-lip loop is the
  quad-mesh edge loop through the upper and lower inner-lip midline vertices (a closed loop
  of 38 vertices on hm08); every face on the bag's side of it is removed, so the loop becomes
  the mouth opening, behind which lipstim builds its own lining, cavity, teeth and tongue.
* **Cut.**  Faces entirely above a horizontal plane ``cut_below_chin_mm`` under the chin are
  kept, with the largest connected piece (head, neck and shoulders); the cut edge lies far
  below every framing the views offer.
* **Units and frame.**  Decimetres to millimetres; the caller places the head in lipstim's
  face frame.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass

import numpy as np

from stimuli.face.makehuman.obj import ObjMesh
from visemes.errors import LipstimError


@dataclass(frozen=True)
class HeadMesh:
    """The cut head (quads), in mm, indexed into the base mesh by ``source``.

    Attributes
    ----------
    vertices : (N, 3) float64 mm, hm08 axes (not yet in lipstim's face frame).
    quads : (M, 4) int64 indices into ``vertices``.
    quad_uvs : (M, 4) int64 indices into ``uvs``.
    uvs : (T, 2) float64.
    source : (N,) int64, each vertex's index in the hm08 base mesh (the rig's indices).
    mouth_loop : (K,) int64, the opening's loop, indices into ``vertices``, in order.
    """

    vertices: np.ndarray
    quads: np.ndarray
    quad_uvs: np.ndarray
    uvs: np.ndarray
    source: np.ndarray
    mouth_loop: np.ndarray

    def index(self, base_index: int) -> int:
        """The head's vertex index of hm08 vertex ``base_index``."""
        hit = np.flatnonzero(self.source == base_index)
        if hit.size == 0:
            raise LipstimError(f"hm08 vertex {base_index} is not part of the cut head")
        return int(hit[0])


def _neighbours(quads: np.ndarray) -> dict[int, set[int]]:
    nb: dict[int, set[int]] = defaultdict(set)
    for q in quads:
        for i in range(4):
            a, b = int(q[i]), int(q[(i + 1) % 4])
            nb[a].add(b)
            nb[b].add(a)
    return nb


def edge_loop(quads: np.ndarray, start: int, toward: int, limit: int = 400) -> np.ndarray:
    """The quad-mesh edge loop through edge (start, toward): at each valence-4 vertex it goes
    on along the edge that shares no face with the one it came along."""
    nb = _neighbours(quads)
    faces_of: dict[int, set[int]] = defaultdict(set)
    for k, q in enumerate(quads):
        for v in q:
            faces_of[int(v)].add(k)
    loop, prev, cur = [start], start, toward
    while cur != start:
        if len(loop) > limit:
            raise LipstimError(f"hm08: the edge loop from vertex {start} does not close")
        loop.append(cur)
        if len(nb[cur]) != 4:
            raise LipstimError(f"hm08: vertex {cur} on the loop from {start} is not of valence 4")
        shared = faces_of[cur] & faces_of[prev]
        nxt = [n for n in nb[cur] if n != prev and not (faces_of[n] & shared)]
        if len(nxt) != 1:
            raise LipstimError(f"hm08: the edge loop from vertex {start} branches at {cur}")
        prev, cur = cur, nxt[0]
    return np.asarray(loop, dtype=np.int64)


def _components(quads: np.ndarray, blocked: set[int], seed_faces: np.ndarray) -> np.ndarray:
    """Faces reachable from ``seed_faces`` across edges none of whose vertices... (flood fill
    over shared edges that are not edges between two ``blocked`` vertices)."""
    edge_faces: dict[tuple[int, int], list[int]] = defaultdict(list)
    for k, q in enumerate(quads):
        for i in range(4):
            a, b = int(q[i]), int(q[(i + 1) % 4])
            edge_faces[(min(a, b), max(a, b))].append(k)
    reached = np.zeros(len(quads), dtype=bool)
    stack = list(map(int, seed_faces))
    reached[stack] = True
    while stack:
        k = stack.pop()
        q = quads[k]
        for i in range(4):
            a, b = int(q[i]), int(q[(i + 1) % 4])
            if a in blocked and b in blocked:
                continue
            for j in edge_faces[(min(a, b), max(a, b))]:
                if not reached[j]:
                    reached[j] = True
                    stack.append(j)
    return reached


def cut_head(
    mesh: ObjMesh,
    upper_inner: int,
    lower_inner: int,
    bag_vertex: int,
    chin: int,
    cut_below_chin_mm: float,
    mm_per_unit: float,
) -> HeadMesh:
    """The head and shoulders of the ``body`` group, with the mouth bag removed.

    Parameters
    ----------
    upper_inner, lower_inner : hm08 indices of the inner-lip midline vertices.
    bag_vertex : an hm08 vertex inside the mouth bag (the palate).
    chin : the hm08 index of the chin's lowest midline point.
    cut_below_chin_mm : where the horizontal cut lies, mm under the chin.
    """
    quads, quad_uvs = mesh.groups["body"]
    nb = _neighbours(quads)
    side = [n for n in nb[upper_inner] if abs(mesh.vertices[n, 0]) > 1e-6]
    if not side:
        raise LipstimError(f"hm08: vertex {upper_inner} has no neighbour off the midline")
    loop = edge_loop(quads, upper_inner, max(side, key=lambda n: mesh.vertices[n, 0]))
    if lower_inner not in set(loop.tolist()):
        raise LipstimError(
            f"hm08: the loop through vertex {upper_inner} misses vertex {lower_inner}: "
            "the rig's lip vertices do not match this mesh"
        )
    blocked = set(loop.tolist())
    seed = np.flatnonzero((quads == bag_vertex).any(axis=1))
    bag = _components(quads, blocked, seed)
    if bag.mean() > 0.2:
        raise LipstimError("hm08: the mouth bag is not closed off by the inner-lip loop")
    keep = ~bag
    y_cut = mesh.vertices[chin, 1] - cut_below_chin_mm / mm_per_unit
    keep &= (mesh.vertices[quads, 1] > y_cut).all(axis=1)
    # The largest connected piece (the head, neck and shoulders; not cut-off fingertips).
    kept = np.flatnonzero(keep)
    piece = _components(quads[kept], set(), np.array([0]))
    sizes = piece.sum()
    if sizes < 0.5 * len(kept):
        first = kept[np.flatnonzero(~piece)[0]]
        piece = _components(quads[kept], set(), np.array([int(np.searchsorted(kept, first))]))
    kept = kept[piece]
    q, t = quads[kept], quad_uvs[kept]
    source, inverse = np.unique(q, return_inverse=True)
    new_q = inverse.reshape(q.shape)
    lookup = {int(s): i for i, s in enumerate(source)}
    return HeadMesh(
        vertices=mesh.vertices[source] * mm_per_unit,
        quads=new_q.astype(np.int64),
        quad_uvs=t,
        uvs=mesh.uvs,
        source=source.astype(np.int64),
        mouth_loop=np.asarray([lookup[int(v)] for v in loop], dtype=np.int64),
    )
