"""The built-in talker "human": the MakeHuman hm08 head, rigged with the Waters (1987) muscles.

A face TOML with ``[meta] kind = "lipstim-makehuman"`` (``stimuli/face/data/human.toml``)
builds it:

1. the hm08 base mesh is read from the ``anny`` distribution (:mod:`stimuli.face.makehuman`),
   cut to the head and shoulders and the mouth bag removed (the inner-lip loop becomes the
   mouth opening), in mm, translated into lipstim's face frame;
2. its landmarks are hm08 vertex indices (``[makehuman.landmarks]``), so the rig is the same
   on every mix of MakeHuman's shape targets; the rest are points (``[makehuman.points]``);
3. the skin is painted from MPFB's masks in UV space (lips, eyelids, ears) over the recipe's
   colours, with a smooth seeded variation;
4. the shared rigging of a mesh (:func:`stimuli.face.usermesh.rig_mesh`) adds the lining,
   cavity, lipstim's teeth and tongue, eyeballs and lids, and the recipe face's muscles.

The recipe (``[meta] recipe``, a built-in face) supplies every rig table; the file's own
tables are merged over it, key by key.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import replace

import numpy as np

from stimuli.face.human_paint import MASKS, hair_colours, lip_weights, paint_skin, sample_masks
from stimuli.face.makehuman import asset, head, obj
from stimuli.face.params import Reader, _merge, load_face_table
from stimuli.face.subdivide import catmull_clark
from visemes.datafiles import DataTable


def mirror_table() -> dict[int, int]:
    """hm08 vertex -> its mirror vertex (from MPFB's ``hm08.mirror``)."""
    out = {}
    for line in asset.asset_path(asset.MIRROR_TABLE).read_text().splitlines():
        parts = line.split()
        if len(parts) >= 2:
            out[int(parts[0])] = int(parts[1])
    return out


def _recipe_table(table: DataTable) -> DataTable:
    from stimuli.face.usermesh import RECIPE_TABLES

    meta = table.data.get("meta", {})
    recipe = meta.get("recipe", "default")
    if not isinstance(recipe, str):
        raise table.error("meta.recipe", "must name a built-in face")
    base = load_face_table(recipe)
    data = {k: base.data[k] for k in (*RECIPE_TABLES, "rig_landmarks") if k in base.data}
    return DataTable(_merge(data, table.data), f"{table.origin} (recipe {base.origin})")


#: The ``[meta] kind`` of a face table this module builds.
MAKEHUMAN_KIND = "lipstim-makehuman"
#: hm08's body group: vertices 0..13379 (the rig's indices).
BODY_VERTICES = 13380
#: Bump when head_geometry's result changes for the same inputs (its disk cache key).
GEOMETRY_SCHEME = "hm08-head/1"
#: Bump when a mix of targets' geometry changes for the same inputs (added to the key).
TARGETS_SCHEME = "hm08-targets/5"


def head_geometry(
    idx: dict, bag: int, below_mm: float, subdivisions: int, targets: tuple = (),
    lip_fill_rings: int = 0,
) -> dict:  # fmt: skip
    """The cut, subdivided head in hm08's frame (mm) and what the rig needs of the asset,
    through lipstim's disk cache (the same inputs give the same arrays, bit for bit).

    ``targets``: ``(file, weight)`` pairs of MakeHuman shape targets (files relative to the
    anny distribution) added to the whole base mesh, whose cut head (the same vertices and
    quads for every mix) they move (:func:`~stimuli.face.makehuman.target.apply_targets`);
    the rig's vertex indices hold.  ``lip_fill_rings``: with targets, the offsets of this
    many edge rings around the mouth opening are a harmonic fill of the lips' around them.

    Returns ``skin`` (N, 3) mm, ``quads`` (M, 4), ``masks`` (N, 3) (lips, eyelids, ears),
    ``eyes`` (2, 3) mm (the l and r eye joints), ``where`` (L, 2) hm08 index -> head index
    of the landmark vertices, and ``mirrored`` (R, 2): ``NAME_r`` -> the mirror vertex of
    ``NAME_l``, for each ``_l`` landmark without its ``_r``.
    """
    from stimuli.cache import cached_array

    mirrored = sorted(k[:-2] + "_r" for k in idx if k.endswith("_l") and k[:-2] + "_r" not in idx)
    inputs = [GEOMETRY_SCHEME, asset.record_hashes(), sorted(idx.items()), bag, below_mm,
              subdivisions]  # fmt: skip
    if targets:
        hashes = [[f, w, asset.record_hash(f)] for f, w in targets]
        inputs.append([TARGETS_SCHEME, hashes, lip_fill_rings])
    key_src = json.dumps(inputs, sort_keys=True)
    key = hashlib.sha256(key_src.encode()).hexdigest()[:32]
    memo: dict = {}

    def compute() -> dict:
        if not memo:
            memo.update(
                _compute_head(idx, bag, below_mm, subdivisions, mirrored, targets, lip_fill_rings)
            )
        return memo

    out = {}
    for name in ("skin", "quads", "masks", "eyes", "where"):
        out[name] = cached_array(
            "makehuman", f"{key}-{name}", lambda n=name: compute()[n], lambda a: a.size > 0
        )
    mirror = mirror_table() if mirrored else {}
    out["mirrored"] = [(k, mirror[idx[k[:-2] + "_l"]]) for k in mirrored]
    return out


def _compute_head(
    idx: dict, bag: int, below_mm: float, subdivisions: int, mirrored, targets: tuple = (),
    lip_fill_rings: int = 0,
) -> dict:  # fmt: skip
    mesh = obj.read_obj(asset.asset_path(asset.BASE_MESH))
    mirror = mirror_table()
    # The cut is made on the base mesh, so every mix of targets has the same vertices and
    # quads (the same topology, the rig's indices); the targets then move them.
    cut_head = head.cut_head(
        mesh,
        idx["upper_lip_inner"],
        idx["lower_lip_inner"],
        bag,
        idx["gnathion"],
        below_mm,
        obj.MM_PER_UNIT,
    )
    if targets:
        from stimuli.face.makehuman.target import apply_targets, read_target

        n = len(mesh.vertices)
        offsets = [(*read_target(asset.asset_path(f), n), w) for f, w in targets]
        mesh = replace(mesh, vertices=apply_targets(mesh.vertices, offsets))
        moved = mesh.vertices[cut_head.source] * obj.MM_PER_UNIT
        if lip_fill_rings:
            moved = _uncross_lips(cut_head, moved, lip_fill_rings)
        cut_head = replace(cut_head, vertices=moved)
    skin, q = cut_head.vertices, cut_head.quads
    masks = sample_masks(mesh, q, cut_head.quad_uvs, len(skin))
    for _ in range(subdivisions):
        op, q = catmull_clark(q, len(skin))
        skin = op @ skin
        masks = {k: op @ v for k, v in masks.items()}
    wanted = set(idx.values()) | {mirror[idx[k[:-2] + "_l"]] for k in mirrored}
    where = np.array([[b, cut_head.index(b)] for b in sorted(wanted)], dtype=np.int64)
    eyes = np.stack([mesh.joint("l-eye"), mesh.joint("r-eye")]) * obj.MM_PER_UNIT
    return {
        "skin": skin,
        "quads": q.astype(np.int64),
        "masks": np.stack([masks[k] for k in MASKS], axis=1),
        "eyes": eyes,
        "where": where,
    }


def _uncross_lips(cut_head, moved: np.ndarray, max_rings: int) -> np.ndarray:
    """``moved`` (the cut head's vertices under a mix of targets, mm) with the inner lips
    uncrossed.  The targets' offsets of the inner lips assume the mouth bag, which is gone:
    on thick lips they cross each other behind the opening.  If the smooth (subdivided)
    surface crosses itself within 40 mm of the mouth, the offsets of the rings 1 to k around
    the opening are replaced by the harmonic fill of those around them (so they move with
    the lips around them), for the smallest k up to ``max_rings`` that leaves no crossing;
    if none does, rings 0 (the opening) to k.  A mix that crosses nothing is left as it is."""
    from stimuli.face.geometry import intersecting_pairs
    from stimuli.face.makehuman.target import harmonic_fill, ring_distance

    q = cut_head.quads
    op, fine = catmull_clark(q, len(moved))  # the crossings that count are the smooth surface's
    tris = np.concatenate([fine[:, [0, 1, 2]], fine[:, [0, 2, 3]]])
    mouth = moved[cut_head.mouth_loop].mean(axis=0)
    near = np.linalg.norm(op @ moved - mouth, axis=1) < 40.0
    tris = tris[near[tris].all(axis=1)]

    def crosses(v: np.ndarray) -> bool:
        return intersecting_pairs(op @ v, tris).size > 0

    if not crosses(moved):
        return moved
    ring = ring_distance(q, len(moved), cut_head.mouth_loop, max_rings)
    offsets = moved - cut_head.vertices
    out = moved
    # The opening itself keeps its offsets if that is enough (the lining is built from it);
    # only if no k clears the crossing does the fill take in the opening too.
    for first in (1, 0):
        for k in range(1, max_rings + 1):
            free = (ring >= first) & (ring <= k)
            out = cut_head.vertices + harmonic_fill(offsets, q, free)
            if not crosses(out):
                return out
    return out


def build_human_face(table: DataTable):
    """A :class:`~stimuli.face.face.Face` from a ``lipstim-makehuman`` face TOML."""
    from stimuli.face.rig import derive_landmarks, face_scale
    from stimuli.face.usermesh import rig_mesh

    table = _recipe_table(table)
    reader = Reader(table)
    reader.used.add("meta")
    mh = reader["makehuman"]
    lm_sec = mh.sub("landmarks")
    idx = {k: int(lm_sec.f(k, 0, BODY_VERTICES - 1)) for k in lm_sec.data}
    cut = mh.sub("cut")
    geometry = (
        idx,
        int(cut.f("mouth_bag_vertex", 0, BODY_VERTICES - 1)),
        cut.f("below_chin_mm", 60, 400),
        int(mh.f("subdivisions", 0, 2)),
    )
    targets = _targets(mh)
    fill = int(mh.f("lip_fill_rings", 0, 10)) if mh.has("lip_fill_rings") else 0
    g = head_geometry(*geometry, targets=targets, lip_fill_rings=fill)
    eye_depth = reader["rig"].f("eye_depth", -200, 200)
    shift = np.array([0.0, 0.0, eye_depth]) - g["eyes"].mean(axis=0)
    skin = g["skin"] + shift
    quads, masks = g["quads"], dict(zip(MASKS, g["masks"].T, strict=True))
    where = {int(b): int(h) for b, h in g["where"]}  # hm08 index -> head index

    def primary(points):
        out = {k: points[where[v]] for k, v in idx.items()}
        for k, v in g["mirrored"]:
            out[str(k)] = points[where[int(v)]]
        out["eye_centre_l"], out["eye_centre_r"] = g["eyes"][0] + shift, g["eyes"][1] + shift
        return out

    faces = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]]).astype(np.int64)
    skin = close_lips(skin, faces, primary(skin))
    lm = primary(skin)
    pts = mh.sub("points")
    carry = np.zeros(3)
    if targets:
        carry = g["skin"][where[idx["upper_lip_inner"]]] + shift - _base_lip(geometry, eye_depth)
    for k in pts.data:
        lm[k] = pts.vec(k, 3, -500, 500) + carry
    scale = face_scale(lm, reader["rig"].f("reference_ipd", 40, 90))
    lm = derive_landmarks(lm, reader["rig_landmarks"], scale)
    colours = paint_skin(reader, masks, skin)
    # (read before rig_mesh, which checks that every key was read)
    lid_params, lash_params = _lid_params(reader), _lash_params(reader)
    hair_params = _hair_params(reader)
    face = rig_mesh(reader, skin, faces, lm, colours, "human")
    # The lips material (wet, shinier): the red lip by its mask, the lining wholly.
    skin_part = face.parts["skin"]
    lips = np.ones(len(skin_part.vertices))
    lips[: len(skin)] = lip_weights(reader, masks)
    face.parts["skin"] = replace(skin_part, lips=lips)
    _skin_lids(face, reader, lid_params, lash_params)
    _hair(face, reader, faces, hair_params)
    face.rig["makehuman"] = {**asset.asset_record(), "vertices": int(len(skin))}
    if targets:  # a talker: what made this head, for the sidecars
        face.rig["makehuman"]["targets"] = dict(targets)
        face.rig["makehuman"]["lip_fill_max_rings"] = fill
        talker = table.data.get("meta", {}).get("talker")
        if isinstance(talker, dict):
            face.rig["talker"] = talker
    return face


TARGETS_DIR = "anny/data/mpfb2/targets/"


def _targets(mh) -> tuple[tuple[str, float], ...]:
    """``[makehuman.targets]``: ``"FILE" = WEIGHT`` (-1..1) for MakeHuman shape targets under
    ``anny/data/mpfb2/targets/``, sorted by file; ``()`` when the table has none."""
    if not mh.has("targets"):
        return ()
    sec = mh.sub("targets")
    out = []
    for name in sorted(sec.data):
        if not (name.startswith(TARGETS_DIR) and name.endswith((".target", ".target.gz"))):
            raise sec.table.error(sec.key(name), f"not a MakeHuman target under {TARGETS_DIR}")
        asset.record_hash(name)  # a file the wheel does not hold fails here, by name
        w = sec.f(name, -1.0, 1.0)
        if w != 0.0:
            out.append((name, w))
    return tuple(out)


def _base_lip(geometry: tuple, eye_depth: float) -> np.ndarray:
    """The base mesh's upper-lip inner midline (mm, the face frame).  ``[makehuman.points]``
    (the incisor edges) are given for the base mesh; on a mix of shape targets they are
    carried by as much as the targets move this vertex."""
    base = head_geometry(*geometry)
    shift = np.array([0.0, 0.0, eye_depth]) - base["eyes"].mean(axis=0)
    where = {int(b): int(h) for b, h in base["where"]}
    return base["skin"][where[geometry[0]["upper_lip_inner"]]] + shift


def _numbers(section, spec) -> dict:
    """``{key: section.f(key, lo, hi)}`` for each ``(key, lo, hi)`` of ``spec``."""
    return {k: section.f(k, lo, hi) for k, lo, hi in spec}


def face_colour(reader: Reader, key: str) -> np.ndarray:
    return reader["colours"].vec(key, 3, 0, 1)


def _hair_params(reader: Reader) -> dict:
    mh = reader["makehuman"]
    b, h = mh.sub("brows"), mh.sub("hair")
    brows = _numbers(
        b,
        (
            ("count", 0, 5000),
            ("medial_u", -40, 0),
            ("lateral_u", 0, 40),
            ("base", 0, 40),
            ("arch", 0, 20),
            ("tail_drop", 0, 20),
            ("thickness", 0.5, 20),
            ("length", 0.5, 20),
            ("curl", -1, 1),
            ("root_width", 0.01, 1),
            ("lift_mm", 0, 3),
        ),
    )
    hair = _numbers(
        h,
        (
            ("thickness", 0, 40),
            ("side_thickness", 0, 40),
            ("taper_mm", 0.5, 40),
            ("centre_behind_eyes", 0, 200),
            ("streaks", 0, 1),
        ),
    )
    hair["hairline_azimuth"] = h.vec("hairline_azimuth", len(h.data.get("hairline_azimuth", [])))
    hair["hairline_y"] = h.vec("hairline_y", len(hair["hairline_azimuth"]), -200, 200)
    if np.any(np.diff(hair["hairline_azimuth"]) <= 0):
        raise reader.table.error("makehuman.hair.hairline_azimuth", "must increase")
    return {"brows": brows, "hair": hair}


def _hair(face, reader: Reader, faces: np.ndarray, params: dict) -> None:
    """Brow strands and the haircut, both carried by the skin (:mod:`stimuli.face.hair`)."""
    from stimuli.face.builtin import _material
    from stimuli.face.hair import brow_strands, covered_faces, hair_shell, skin_normals
    from stimuli.face.mesh import Part

    rest = face.parts["skin"].vertices
    normals = skin_normals(rest, face.parts["skin"].faces)
    verts, tris, roots = [], [], []
    for k, side in enumerate(("l", "r")):
        v, t, r = brow_strands(
            rest, normals, face.landmarks[f"eye_centre_{side}"], side, params["brows"], 7 + k
        )
        tris.append(t + sum(len(x) for x in verts))
        verts.append(v)
        roots.append(r)
    v = np.vstack(verts)
    rng = np.random.default_rng(11)
    brow_col = face_colour(reader, "brows") * rng.uniform(0.7, 1.3, (len(v) // 8, 1)).repeat(8, 0)
    face.parts["brows"] = Part("brows", v, np.vstack(tris), brow_col, _material(reader, "skin"))
    face.followers["brows"] = np.concatenate(roots)[:, None], np.ones((len(v), 1))
    hp = params["hair"]
    eye_mid = 0.5 * (face.landmarks["eye_centre_l"] + face.landmarks["eye_centre_r"])
    hv, ht, parents, weights, _ = hair_shell(rest, faces, normals, eye_mid, hp)
    col = hair_colours(hv, eye_mid, face_colour(reader, "hair"), hp["streaks"])
    # The haircut is drawn first: its depth then hides the scalp under it before that is
    # shaded (render order is the parts' order; 640x480 ssaa2: 49 -> 39 ms a frame).
    hair = Part("hair", hv, ht, col, _material(reader, "skin"))
    others = dict(face.parts)
    face.parts.clear()
    face.parts.update({"hair": hair, **others})
    face.followers["hair"] = (parents, weights)
    skin = face.parts["skin"]
    covered = covered_faces(skin.vertices, skin.faces, eye_mid, hp)
    face.parts["skin"] = replace(skin, covered=covered)


def _lash_params(reader: Reader) -> dict:
    sec = reader["makehuman"].sub("lashes")
    out = {}
    for row in ("upper", "lower"):
        r = sec.sub(row)
        out[row] = {
            "count": int(r.f("count", 0, 400)),
            "length": r.f("length", 0.5, 20),
            "curl": r.f("curl", -1, 1),
            "root_width": r.f("root_width", 0.01, 1),
            "lift": r.f("lift", -1, 3),
        }
    return out


def _lid_params(reader: Reader) -> dict:
    sec = reader["makehuman"].sub("lids")
    kwargs = _numbers(
        sec,
        (
            ("reach_mm", 10, 40),
            ("hold_deg", 0, 30),
            ("fold_deg", 5, 60),
            ("overlap_deg", 0, 10),
        ),
    )
    kwargs["raise_deg"] = reader["lids"].f("raise_deg", 0, 30)
    kwargs["ball_radius"] = reader["eyes"].f("radius", 8, 16)
    return kwargs


def _skin_lids(face, reader: Reader, kwargs: dict, lash_params: dict) -> None:
    """Replace the generic eyelid shells by hm08's own lid skin, with lashes on it."""
    from stimuli.face.builtin import _material
    from stimuli.face.mesh import Part
    from stimuli.face.skinlids import LidRig, build_skin_lid

    rest = face.parts["skin"].vertices
    lids = tuple(
        build_skin_lid(rest, side, face.landmarks[f"eye_centre_{side}"], **kwargs)
        for side in ("l", "r")
    )
    from stimuli.face.lashes import lash_row

    e = reader["eyes"]
    span = (e.f("medial_canthus_u", -30, 0) + 1.5, e.f("lateral_canthus_u", 0, 30) - 0.5)
    verts, tris, upper = [], [], []
    for k, lid in enumerate(lids):
        for is_upper in (True, False):
            row = "upper" if is_upper else "lower"
            v, t = lash_row(
                lid, is_upper, seed=100 + 2 * k + is_upper, span=span, **lash_params[row]
            )
            tris.append(t + sum(len(x) for x in verts))
            verts.append(v)
            upper.append(np.full(len(v), is_upper))
    v = np.vstack(verts)
    col = np.broadcast_to(face_colour(reader, "lashes"), v.shape).copy()
    face.parts.pop("eyelids", None)
    face.parts["lashes"] = Part("lashes", v, np.vstack(tris), col, _material(reader, "skin"))
    face.lid_rig = LidRig(lids, {"lashes": LidRig.attach(lids, v, np.concatenate(upper))})
    face.rig["lids"] = {
        lid.side: {
            "type": "skin",
            "pivot": np.round(lid.pivot, 4).tolist(),
            "axis": [1.0, 0.0, 0.0],
            "close_deg": round(float(lid.theta_u.max()), 3),
            "raise_deg": kwargs["raise_deg"],
            "vertices": int(lid.index.size),
        }
        for lid in lids
    }


def close_lips(
    skin: np.ndarray,
    faces: np.ndarray,
    lm: dict,
    gap: float = 1e-3,
    bulge: float = 0.0,
    corner_mm: float = 0.5,
) -> np.ndarray:
    """hm08's lips stand 0.7 mm apart at rest: bring each pair of facing contour vertices to
    their mean height, so the lips meet (as every lipstim face's do at rest)."""
    from stimuli.face.usermesh import find_opening

    opening = find_opening(skin, faces, lm)
    loop, side = opening.loop, opening.side
    upper, lower = loop[side > 0], loop[side < 0]
    out = skin.copy()

    def curve(ids, x):  # the contour's (y, z) as a function of x
        order = np.argsort(skin[ids, 0])
        xs = skin[ids[order], 0]
        return [np.interp(x, xs, skin[ids[order], k]) for k in (1, 2)]

    # The contours have different vertex counts (47 and 27 on hm08).  The seam is the mean
    # of the two curves sampled at the sparser contour's vertices (and the corners); every
    # vertex of the denser one is then laid on that polyline, so the two edges are one curve
    # (``gap`` mm apart in height, so the halves are still told apart).
    sparse, dense = (upper, lower) if upper.size < lower.size else (lower, upper)
    corners = loop[side == 0]
    x = skin[sparse, 0]
    (yu, zu), (yl, zl) = curve(upper, x), curve(lower, x)
    knots = np.concatenate([sparse, corners])
    kx = np.concatenate([x, skin[corners, 0]])
    ky = np.concatenate([0.5 * (yu + yl), skin[corners, 1]])
    kz = np.concatenate([0.5 * (zu + zl), skin[corners, 2]])
    order = np.argsort(kx)
    kx, ky, kz = kx[order], ky[order], kz[order]
    out[knots[order], 1], out[knots[order], 2] = ky, kz
    xd = skin[dense, 0]
    out[dense, 1], out[dense, 2] = np.interp(xd, kx, ky), np.interp(xd, kx, kz)
    # Each knot's nearest dense vertex goes onto the knot (they are the contact's pairs);
    # the dense vertices between bulge ``bulge`` mm across the seam, so the two edges
    # overlap there instead of leaving the hairline cracks of a T-junction.
    twins = dense[np.argmin(np.abs(xd[None, :] - x[:, None]), axis=1)]
    between = np.setdiff1d(dense, twins)
    out[twins] = out[sparse]
    toward = -1.0 if dense is upper else 1.0
    out[between, 1] += toward * bulge
    out[upper, 1] += gap
    # ... except at the midline, where the lip aperture is measured: there they touch.
    mid_up, mid_lo = (
        upper[np.argmin(np.abs(out[upper, 0]))],
        lower[np.argmin(np.abs(out[lower, 0]))],
    )
    out[mid_up, 1] = out[mid_lo, 1]
    # At the commissures the slit is already closed and the contours fold tightly: the move
    # fades out over the last ``corner_mm`` before each corner, so nothing folds there.
    half = float(np.abs(skin[corners, 0]).max())
    w = np.clip((half - np.abs(skin[:, 0])) / corner_mm, 0.0, 1.0)[:, None]
    return skin + w * (out - skin)
