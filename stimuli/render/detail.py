"""Render level of detail: fewer triangles where the surface is flat, on the same vertices.

Mesa's llvmpipe sets up every front-facing triangle on one core, whatever its size on screen,
and a face mesh made dense enough for the muscle model has several triangles per pixel away
from the mouth.  This module reduces the triangles the renderer *draws* (its index buffer),
never the mesh that is posed and measured: the vertices, the muscle model, the normals (from
the full mesh) and every measure are untouched.

Method: quadric error metrics (Garland & Heckbert 1997, "Surface simplification using quadric
error metrics", SIGGRAPH), in the half-edge-collapse form -- a vertex ``u`` is merged onto a
neighbour ``v`` and never moved, so the reduced triangles index the part's own vertices and
follow its deformation -- with the error summed over several reference poses, as in Mohr &
Gleicher (2003, "Deformation sensitive decimation"), so a region that is flat at rest but
bends when the jaw opens or a muscle pulls keeps its triangles.  Collapses are applied in
rounds of independent ones (no two touch the same triangle), cheapest first.

lipstim's interpretation (not from the papers): a collapse ``u -> v`` is allowed only when

* every reference pose keeps ``v`` within ``max_error_mm`` of every original plane merged into
  it (the quadric is the unweighted *sum* of squared distances, so this bounds each one);
* the normals ``v`` now stands for stay within ``max_normal_deg`` of its own in every pose, and
  the colours (linear RGB) and lip weights within ``max_colour`` (so Gouraud shading and the
  painted face come out the same), the materials equal;
* no surviving triangle turns by more than ``max_turn_deg`` in any pose (no fold-overs), the
  edge is manifold (its ends share exactly two neighbours), and ``u`` is not in ``keep``, on
  an open boundary of the part, or on a colour edge (an edge whose ends differ by more than
  ``max_colour``) or a material edge: moving along it would move the edge in the image,
  however flat the surface.

The presets (``stimuli/render/data/detail.toml``) give the limits in output pixels; the
renderer converts them to mm at the face.  Reductions are cached on disk by a hash of all
their inputs (:mod:`stimuli.cache`: ``$LIPSTIM_CACHE``, else ``$XDG_CACHE_HOME/lipstim``,
else ``~/.cache/lipstim``); the same inputs always give the same triangles, cached or not.

No OpenGL here; :class:`stimuli.render.renderer.FaceRenderer` uses the result.
"""

from __future__ import annotations

import functools
import hashlib
import json
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from scipy.sparse import csr_matrix

from stimuli.cache import cached_array
from visemes.datafiles import load_table
from visemes.errors import LipstimError

#: Changes whenever the reduction would give other triangles for the same inputs (part of
#: the cache key, and recorded).
ALGORITHM = "lipstim qem-half-edge 2"
MOUTH_LANDMARKS = ("upper_lip_contour_index", "lower_lip_contour_index", "mouth_loop_index",
                   "mouth_corner_l_index", "mouth_corner_r_index")  # fmt: skip


@dataclass(frozen=True)
class DetailLimits:
    """How far the drawn surface may depart from the full mesh (units as named)."""

    max_error_mm: float
    max_normal_deg: float
    max_colour: float
    max_turn_deg: float
    max_rounds: int = 60


@dataclass(frozen=True)
class Detail:
    """A level-of-detail preset (``stimuli/render/data/detail.toml``; units as named)."""

    name: str
    reduce: bool
    parts: tuple[str, ...] = ()
    max_error_px: float = 0.0
    max_normal_deg: float = 0.0
    max_colour: float = 0.0
    max_turn_deg: float = 0.0
    mouth_radius_mm: float = 0.0
    back_face_margin_deg: float | None = None

    def limits(self, mm_per_px: float) -> DetailLimits:
        return DetailLimits(self.max_error_px * mm_per_px, self.max_normal_deg,
                            self.max_colour, self.max_turn_deg)  # fmt: skip

    def as_dict(self) -> dict:
        d = asdict(self)
        d["parts"] = list(self.parts)
        return d if self.reduce else {"name": self.name, "reduce": False}


PRESET_KEYS = ("reduce", "parts", "max_error_px", "max_normal_deg", "max_colour",
               "max_turn_deg", "mouth_radius_mm", "back_face_margin_deg")  # fmt: skip


def load_detail(name: str = "reduced", presets: str | Path = "detail") -> Detail:
    """A level-of-detail preset by name (``reduced``, ``full``)."""
    table = load_table("stimuli.render", presets)
    section = table.section("detail")
    if name not in section:
        raise LipstimError(
            f"unknown level of detail '{name}' in {table.origin}; valid: {', '.join(section)}"
        )
    spec, where = section[name], f"detail.{name}"
    unknown = sorted(set(spec) - set(PRESET_KEYS))
    if unknown:
        raise table.error(f"{where}.{unknown[0]}", f"unknown key; valid: {', '.join(PRESET_KEYS)}")
    reduce = spec.get("reduce")
    if not isinstance(reduce, bool):
        raise table.error(f"{where}.reduce", f"must be true or false, got {reduce!r}")
    if not reduce:
        return Detail(name, False)
    parts = spec.get("parts")
    if not isinstance(parts, list) or not all(isinstance(x, str) for x in parts):
        raise table.error(f"{where}.parts", "must be a list of part names")
    n = lambda key, lo, hi: table.number(spec, key, where, lo=lo, hi=hi)  # noqa: E731
    margin = n("back_face_margin_deg", 0.0, 90.0) if "back_face_margin_deg" in spec else None
    return Detail(name, True, tuple(parts), n("max_error_px", 0.0, 10.0),
                  n("max_normal_deg", 0.0, 90.0), n("max_colour", 0.0, 1.0),
                  n("max_turn_deg", 0.0, 90.0), n("mouth_radius_mm", 0.0, 500.0),
                  margin)  # fmt: skip


def reference_pose_values(channels: Sequence[str], presets: str | Path = "detail") -> list[dict]:
    """The reference poses as channel values for a face with ``channels`` (a key ending in
    ``*`` sets every channel starting with it; channels the face lacks are left out)."""
    table = load_table("stimuli.render", presets)
    poses = table.data.get("reference_poses", [])
    if not isinstance(poses, list) or not all(isinstance(p, Mapping) for p in poses):
        raise table.error("reference_poses", "must be an array of tables ([[reference_poses]])")
    out = []
    for i, pose in enumerate(poses):
        values = {}
        for key in pose:
            value = table.number(pose, key, f"reference_poses[{i}]", lo=-90.0, hi=90.0)
            if key.endswith("*"):
                values.update({c: value for c in channels if c.startswith(key[:-1])})
            elif key in channels:
                values[key] = value
        out.append(values)
    return out


def _cached(key: str, n_vertices: int, compute) -> np.ndarray:
    """``compute()`` through the disk cache (:mod:`stimuli.cache`, ``detail/``): a cached
    array that is not a valid (K, 3) int64 index array for ``n_vertices`` is recomputed."""

    def valid(faces: np.ndarray) -> bool:
        return (faces.ndim == 2 and faces.shape[1] == 3 and faces.dtype == np.int64
                and (faces.size == 0 or (faces.min() >= 0 and faces.max() < n_vertices)))  # fmt: skip

    return cached_array("detail", key, compute, valid)


def mouth_keep(vertices: np.ndarray, landmarks: Mapping, radius_mm: float) -> np.ndarray:
    """``(N,)`` bool: skin vertices within ``radius_mm`` (at rest) of the lip contours, the
    mouth loop and the mouth corners (those of :data:`MOUTH_LANDMARKS` the face has)."""
    from scipy.spatial import cKDTree

    idx = [np.asarray(landmarks[k], dtype=np.int64).reshape(-1) for k in MOUTH_LANDMARKS
           if k in landmarks]  # fmt: skip
    if not idx or radius_mm <= 0:
        return np.zeros(len(vertices), dtype=bool)
    anchors = np.asarray(vertices)[np.unique(np.concatenate(idx))]
    dist, _ = cKDTree(anchors).query(np.asarray(vertices))
    return dist <= radius_mm


def drawn_faces(
    parts: Mapping,
    poses: Sequence[Mapping[str, np.ndarray]],
    materials: Mapping[str, np.ndarray],
    landmarks: Mapping,
    detail: Detail,
    mm_per_px: float,
    eye: Sequence[float] | None = None,
) -> dict[str, np.ndarray]:
    """The triangles to draw for every part: reduced for ``detail.parts`` (less the faces a
    part marks ``covered``, always hidden by another part), whole otherwise.

    ``poses`` are reference poses (part name -> (N, 3) mm; a part a pose lacks is at rest);
    the rest pose is always the first.  ``materials`` are the renderer's per-vertex material
    values; ``mm_per_px`` converts the preset's pixel limits to mm at the face.  With the
    camera's ``eye`` (mm) and a preset's ``back_face_margin_deg``, the triangles of every part
    that face away from the eye by more than that margin in the rest pose and every
    reference pose are left out too (:func:`facing_away`)."""
    out = {}
    limits = detail.limits(mm_per_px)
    cull = detail.reduce and detail.back_face_margin_deg is not None and eye is not None
    for name, part in parts.items():
        faces = np.asarray(part.faces, dtype=np.int64)
        rest = np.asarray(part.vertices, dtype=np.float64)
        x = [rest] + [np.asarray(p.get(name, rest), dtype=np.float64) for p in poses]
        if any(a.shape != rest.shape for a in x):
            raise LipstimError(
                f"reference pose for part '{name}' has positions of shape "
                f"{next(a.shape for a in x if a.shape != rest.shape)}, not {rest.shape}"
            )
        x = np.stack(x)
        if not detail.reduce or name not in detail.parts:
            out[name] = faces
        else:
            out[name] = _reduced(name, part, faces, x, materials, landmarks, detail, limits,
                                 mm_per_px)  # fmt: skip
        if cull:
            out[name] = out[name][~facing_away(x, out[name], eye, detail.back_face_margin_deg)]
    return out


def facing_away(x: np.ndarray, faces: np.ndarray, eye: Sequence[float], margin_deg: float):
    """(F,) bool: the triangles ``faces`` that turn their back on ``eye`` (mm) by more than
    ``margin_deg`` in every pose of ``x`` ``(P, V, 3)`` mm: the angle between each face's
    normal and the direction to the eye exceeds 90 + ``margin_deg`` degrees.  The renderer
    culls back faces, so dropping these changes no pixel in any pose where they still face
    away; the margin covers poses between the reference ones.  Degenerate triangles are kept."""
    faces = np.asarray(faces, dtype=np.intp).reshape(-1, 3)
    away = np.ones(len(faces), dtype=bool)
    limit = -np.sin(np.radians(margin_deg))
    for p in np.asarray(x, dtype=np.float64):
        a, b, c = p[faces[:, 0]], p[faces[:, 1]], p[faces[:, 2]]
        n = np.cross(b - a, c - a)
        d = np.asarray(eye, dtype=np.float64) - (a + b + c) / 3.0
        scale = np.linalg.norm(n, axis=1) * np.linalg.norm(d, axis=1)
        cos = np.einsum("ij,ij->i", n, d) / np.maximum(scale, 1e-300)
        away &= (cos < limit) & (scale > 0)
    return away


def _reduced(name, part, faces, x, materials, landmarks, detail, limits, mm_per_px):
    """The reduced triangles of one part (cached), less its ``covered`` faces."""
    covered = getattr(part, "covered", None)
    if covered is not None:  # always hidden by another part: never drawn
        faces = faces[~np.asarray(covered, dtype=bool)]
    rest = x[0]
    lips = part.lips if getattr(part, "lips", None) is not None else np.zeros(len(rest))
    attributes = np.hstack([np.sqrt(np.clip(np.asarray(part.colours, dtype=np.float64),
                                            0.0, 1.0)), np.asarray(lips)[:, None]])  # fmt: skip
    keep = (mouth_keep(rest, landmarks, detail.mouth_radius_mm) if name == "skin"
            else np.zeros(len(rest), dtype=bool))  # fmt: skip
    mats = np.asarray(materials[name])
    h = hashlib.sha256(json.dumps([ALGORITHM, detail.as_dict(), repr(float(mm_per_px)),
                                   name]).encode())  # fmt: skip
    for a in (faces, x, attributes, mats, keep):
        h.update(str(a.shape).encode() + str(a.dtype).encode())
        h.update(np.ascontiguousarray(a).tobytes())
    compute = functools.partial(reduce_faces, faces, x, attributes, mats, keep, limits)
    return _cached(h.hexdigest(), len(rest), compute)


def _plane_quadrics(x: np.ndarray, faces: np.ndarray, n: np.ndarray) -> np.ndarray:
    """``(M, P, 10)`` plane quadrics of each face in each pose of ``x`` ``(V, P, 3)``, from
    the faces' normals ``n`` (:func:`_face_normals`, any length):
    ``[a11 a12 a13 a22 a23 a33 b1 b2 b3 c]`` with ``Q(p) = p.A.p + 2 b.p + c``."""
    a = x[faces[:, 0]]
    length = np.linalg.norm(n, axis=-1, keepdims=True)
    n = n / np.where(length > 0, length, 1.0)
    d = -np.einsum("mpk,mpk->mp", n, a)
    nx, ny, nz = n[..., 0], n[..., 1], n[..., 2]
    return np.stack(
        [nx * nx, nx * ny, nx * nz, ny * ny, ny * nz, nz * nz, nx * d, ny * d, nz * d, d * d],
        axis=-1,
    )


def _evaluate(q: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``Q(p)`` for quadrics ``(..., 10)`` at points ``(..., 3)``."""
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    return (
        q[..., 0] * x * x
        + q[..., 3] * y * y
        + q[..., 5] * z * z
        + 2 * (q[..., 1] * x * y + q[..., 2] * x * z + q[..., 4] * y * z)
        + 2 * (q[..., 6] * x + q[..., 7] * y + q[..., 8] * z)
        + q[..., 9]
    )


def _scatter_faces(values: np.ndarray, faces: np.ndarray, n_vertices: int) -> np.ndarray:
    """Sum per-face ``values`` ``(M, ...)`` onto each face's three corners: ``(V, ...)``."""
    out = np.zeros((n_vertices, *values.shape[1:]))
    for k in range(3):
        np.add.at(out, faces[:, k], values)
    return out


def _edges(faces: np.ndarray, n_vertices: int) -> tuple[np.ndarray, np.ndarray]:
    """Unique undirected edges ``(E, 2)`` (low, high) and how many faces use each."""
    e = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    lo, hi = e.min(axis=1), e.max(axis=1)
    keys, counts = np.unique(lo * n_vertices + hi, return_counts=True)
    return np.stack([keys // n_vertices, keys % n_vertices], axis=1), counts


def _adjacency(edges: np.ndarray, n_vertices: int) -> csr_matrix:
    sym = np.r_[edges[:, 0], edges[:, 1]], np.r_[edges[:, 1], edges[:, 0]]
    adj = csr_matrix((np.ones(len(sym[0]), np.int32), sym), shape=(n_vertices, n_vertices))
    adj.sort_indices()
    return adj


def _rings(adj: csr_matrix, centres: np.ndarray, with_centre: bool):
    """``(owner, vertex)`` pairs: each centre's neighbours (and itself first)."""
    deg = np.diff(adj.indptr)[centres] + int(with_centre)
    owner = np.repeat(np.arange(len(centres)), deg)
    offs = np.arange(len(owner)) - np.repeat(np.cumsum(deg) - deg, deg)
    pick = adj.indptr[centres][owner] + offs - int(with_centre)
    ring = adj.indices[np.clip(pick, 0, max(len(adj.indices) - 1, 0))]
    if with_centre:
        ring = np.where(offs == 0, centres[owner], ring)
    return owner, ring


def _independent(u, v, cost, order_key, adj: csr_matrix, n_vertices: int):
    """Indices of collapses ``u -> v`` (one per ``u``) to apply together, and of those refused
    because the edge is not manifold (``u`` and ``v`` must share exactly two neighbours).
    The set is maximal and taken cheapest first (Luby: every candidate cheapest over its
    footprint -- ``u`` and its ring, ``v`` among them -- is taken, those touching it dropped,
    repeat), so no two share a triangle."""
    shared = (adj @ adj).tocoo()
    keys = shared.row.astype(np.int64) * n_vertices + shared.col
    order_k = np.argsort(keys)
    keys, vals = keys[order_k], shared.data[order_k]
    want = u.astype(np.int64) * n_vertices + v
    pos = np.minimum(np.searchsorted(keys, want), len(keys) - 1)
    manifold = np.where(keys[pos] == want, vals[pos], 0) == 2
    idx = np.flatnonzero(manifold)
    idx = idx[np.lexsort((order_key[idx], cost[idx]))]  # cheapest first, ties spread out
    rank = np.empty(len(idx), dtype=np.int64)
    rank[:] = np.arange(len(idx))
    owner, ring = _rings(adj, u[idx], with_centre=True)
    alive = np.ones(len(idx), dtype=bool)
    taken = np.zeros(len(idx), dtype=bool)
    claimed = np.zeros(n_vertices, dtype=bool)
    big = np.iinfo(np.int64).max
    while alive.any():
        live = alive[owner]
        best = np.full(n_vertices, big)
        np.minimum.at(best, ring[live], rank[owner[live]])
        lost = np.bincount(owner[live], best[ring[live]] != rank[owner[live]], len(idx))
        win = alive & (lost == 0)
        taken |= win
        claimed[ring[win[owner]]] = True
        alive &= np.bincount(owner, claimed[ring], len(idx)) == 0
    return idx[taken], np.flatnonzero(~manifold)


def _face_normals(x: np.ndarray, faces: np.ndarray) -> np.ndarray:
    a, b, c = (x[faces[:, k]] for k in range(3))
    return np.cross(b - a, c - a)


def reduce_faces(
    faces: np.ndarray,
    poses: np.ndarray,
    attributes: np.ndarray,
    materials: np.ndarray,
    keep: np.ndarray,
    limits: DetailLimits,
) -> np.ndarray:
    """The triangles to draw for one part.

    Parameters
    ----------
    faces : (M, 3) int, the part's triangles (counter-clockwise from outside).
    poses : (P, V, 3) float, mm: the part's vertices in each reference pose (rest first).
    attributes : (V, A) float, per-vertex colours and weights compared with ``max_colour``.
    materials : (V, B) float, per-vertex material values; merged vertices must match exactly.
    keep : (V,) bool, vertices that are never merged away.
    limits : :class:`DetailLimits`.

    Returns
    -------
    (K, 3) int64, K <= M: a subset of the part's vertices, re-triangulated, same orientation.
    """
    faces = np.asarray(faces, dtype=np.int64)
    x = np.ascontiguousarray(np.swapaxes(np.asarray(poses, dtype=np.float64), 0, 1))  # V, P, 3
    n_vertices = x.shape[0]
    if len(faces) == 0:
        return faces
    fixed = np.array(keep, dtype=bool, copy=True)
    edges, counts = _edges(faces, n_vertices)
    fixed[edges[counts != 2].reshape(-1)] = True  # open boundaries and non-manifold edges
    fixed[np.setdiff1d(np.arange(n_vertices), faces)] = True
    attributes = np.asarray(attributes, dtype=np.float64)
    # Colour edges (an iris, a hairline, the vermilion border) keep every vertex: moving
    # along them would move the edge in the image however flat the surface.
    step = np.abs(attributes[edges[:, 0]] - attributes[edges[:, 1]]).max(axis=1)
    materials = np.asarray(materials)
    other = np.any(materials[edges[:, 0]] != materials[edges[:, 1]], axis=1)
    fixed[edges[(step > limits.max_colour) | other].reshape(-1)] = True

    face_normals = _face_normals(x, faces)
    quadric = _scatter_faces(_plane_quadrics(x, faces, face_normals), faces, n_vertices)
    normals = _scatter_faces(face_normals, faces, n_vertices)  # V, P, 3 (quadric: V, P, 10)
    normals /= np.maximum(np.linalg.norm(normals, axis=-1, keepdims=True), 1e-300)
    cone = np.zeros(n_vertices)  # radians: how far the normals v stands for spread from its own
    spread = np.zeros(n_vertices)  # how far the attributes v stands for spread from its own
    eps2 = limits.max_error_mm**2
    max_cone = np.radians(limits.max_normal_deg)
    cos_turn = np.cos(np.radians(limits.max_turn_deg))
    materials = np.asarray(materials)
    shuffle = np.random.default_rng(1997).permutation(n_vertices)  # fixed: deterministic
    # Each vertex's best collapse (target -1: none), re-evaluated only when its ring changed.
    target = np.full(n_vertices, -1)
    best = np.zeros((n_vertices, 3))  # cost, cone, spread after the collapse
    dirty = ~fixed
    refused: set[int] = set()  # u * V + v: collapses refused while u's ring is unchanged

    for _ in range(limits.max_rounds):
        edges, _ = _edges(faces, n_vertices)
        adj = _adjacency(edges, n_vertices)
        du = np.flatnonzero(dirty)
        dirty[:] = False
        target[du] = -1
        owner, v = _rings(adj, du, with_centre=False)
        u = du[owner]
        ok = np.all(materials[u] == materials[v], axis=1)
        if refused:
            ok &= ~np.isin(u * n_vertices + v, np.fromiter(refused, np.int64, len(refused)))
        u, v = u[ok], v[ok]
        cost = _evaluate(quadric[u] + quadric[v], x[v]).max(axis=1)
        angle = np.arccos(np.clip(np.einsum("epk,epk->ep", normals[u], normals[v]), -1.0, 1.0)).max(
            axis=1
        )
        new_cone = np.maximum(cone[v], cone[u] + angle)
        new_spread = np.maximum(
            spread[v], spread[u] + np.abs(attributes[u] - attributes[v]).max(axis=1)
        )
        ok = (cost <= eps2) & (new_cone <= max_cone) & (new_spread <= limits.max_colour)
        u, v, cost, new_cone, new_spread = u[ok], v[ok], cost[ok], new_cone[ok], new_spread[ok]
        order = np.lexsort((shuffle[v], cost, u))
        first = order[np.r_[True, u[order][1:] != u[order][:-1]]] if len(order) else order
        target[u[first]] = v[first]
        best[u[first]] = np.stack([cost[first], new_cone[first], new_spread[first]], 1)

        cu = np.flatnonzero(target >= 0)
        if len(cu) == 0:
            break
        chosen, bad = _independent(cu, target[cu], best[cu, 0], shuffle[cu], adj, n_vertices)
        # A refused collapse is never tried again while u's ring stays as it is; u looks
        # for its next best target.
        refused.update((cu[bad] * n_vertices + target[cu[bad]]).tolist())
        dirty[cu[bad]] = True
        cu = cu[chosen]
        cv = target[cu]
        # Fold-over check: every surviving face around a merged vertex, in every pose.
        merge = np.full(n_vertices, -1)
        merge[cu] = cv
        around = np.flatnonzero((merge[faces] >= 0).any(axis=1))
        moved = faces[around]
        after = np.where(merge[moved] >= 0, merge[moved], moved)
        survives = (
            (after[:, 0] != after[:, 1])
            & (after[:, 1] != after[:, 2])
            & (after[:, 2] != after[:, 0])
        )
        by = np.max(np.where(merge[moved] >= 0, moved, -1), axis=1)[survives]
        n0 = _face_normals(x, moved[survives])
        n1 = _face_normals(x, after[survives])
        l0, l1 = np.linalg.norm(n0, axis=-1), np.linalg.norm(n1, axis=-1)
        cos = np.einsum("mpk,mpk->mp", n0, n1) / np.maximum(l0 * l1, 1e-300)
        folds = ((cos < cos_turn) | (l1 <= 1e-9 * l0)).any(axis=1)
        refused_u = np.zeros(n_vertices, dtype=bool)
        refused_u[by[folds]] = True
        folded = cu[refused_u[cu]]
        refused.update((folded * n_vertices + target[folded]).tolist())
        dirty[folded] = True
        good = ~refused_u[cu]
        cu, cv = cu[good], cv[good]
        if len(cu) == 0:
            if dirty.any():
                continue  # only refusals this round: their vertices try their next best
            break
        remap = np.arange(n_vertices)
        remap[cu] = cv
        faces = remap[faces]
        faces = faces[(faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2])
                      & (faces[:, 2] != faces[:, 0])]  # fmt: skip
        quadric[cv] += quadric[cu]
        cone[cv] = best[cu, 1]
        spread[cv] = best[cu, 2]
        fixed[cu] = True
        target[cu] = -1
        # Re-evaluate the merged-onto vertices and their new rings.
        hit = np.zeros(n_vertices, dtype=bool)
        hit[cv] = True
        touched = faces[hit[faces].any(axis=1)].reshape(-1)
        dirty[touched] = True
        dirty &= ~fixed
        if refused:  # rings that changed: their refusals no longer hold
            changed = np.zeros(n_vertices, dtype=bool)
            changed[touched] = True
            refused = {k for k in refused if not changed[k // n_vertices]}
    return faces
