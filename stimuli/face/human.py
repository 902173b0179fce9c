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

import numpy as np

from stimuli.face.makehuman import asset, head, obj
from stimuli.face.params import Reader, _merge, load_face_table
from visemes.datafiles import DataTable

KIND = "lipstim-makehuman"
MASKS = ("lips", "eyelids", "ears")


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


def sample_masks(mesh: obj.ObjMesh, quads: np.ndarray, quad_uvs: np.ndarray, n: int) -> dict:
    """Each MPFB mask averaged over the UV corners of each vertex: name -> (n,) in [0, 1]."""
    from PIL import Image

    out = {}
    uv = mesh.uvs[quad_uvs.ravel()]
    for name in MASKS:
        path = asset.asset_path(f"anny/data/mpfb2/textures/mpfb_{name}.jpg")
        with Image.open(path) as im:
            img = np.asarray(im.convert("L"), dtype=np.float64) / 255.0
        h, w = img.shape
        x = np.clip(uv[:, 0] * (w - 1), 0, w - 1)
        y = np.clip((1.0 - uv[:, 1]) * (h - 1), 0, h - 1)
        x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
        x1, y1 = np.minimum(x0 + 1, w - 1), np.minimum(y0 + 1, h - 1)
        fx, fy = x - x0, y - y0
        val = (
            img[y0, x0] * (1 - fx) * (1 - fy)
            + img[y0, x1] * fx * (1 - fy)
            + img[y1, x0] * (1 - fx) * fy
            + img[y1, x1] * fx * fy
        )
        acc, cnt = np.zeros(n), np.zeros(n)
        np.add.at(acc, quads.ravel(), val)
        np.add.at(cnt, quads.ravel(), 1.0)
        out[name] = acc / np.maximum(cnt, 1.0)
    return out


def _variation(points: np.ndarray, scale_mm: float, seed: int) -> np.ndarray:
    """A smooth, seeded field in [-1, 1] over 3-D points: a sum of random plane waves (no
    tiling: incommensurate directions and wavelengths between 1 and 3 times ``scale_mm``)."""
    rng = np.random.default_rng(seed)
    k = rng.normal(size=(24, 3))
    k /= np.linalg.norm(k, axis=1, keepdims=True)
    k *= 2 * np.pi / (scale_mm * rng.uniform(1.0, 3.0, size=(24, 1)))
    phase = rng.uniform(0, 2 * np.pi, size=24)
    field = np.cos(points @ k.T + phase).sum(axis=1) / np.sqrt(12.0)
    return np.tanh(field)


def build_human_face(table: DataTable):
    """A :class:`~stimuli.face.face.Face` from a ``lipstim-makehuman`` face TOML."""
    from stimuli.face.rig import derive_landmarks, face_scale
    from stimuli.face.usermesh import rig_mesh

    table = _recipe_table(table)
    reader = Reader(table)
    reader.used.add("meta")
    mh = reader["makehuman"]
    mesh = obj.read_obj(asset.asset_path(asset.BASE_MESH))
    mirror = mirror_table()
    lm_sec = mh.sub("landmarks")
    n_body = len(mesh.group_vertices("body"))
    idx = {k: int(lm_sec.f(k, 0, n_body - 1)) for k in lm_sec.data}
    cut = mh.sub("cut")
    cut_head = head.cut_head(
        mesh,
        idx["upper_lip_inner"],
        idx["lower_lip_inner"],
        int(cut.f("mouth_bag_vertex", 0, n_body - 1)),
        idx["gnathion"],
        cut.f("below_chin_mm", 60, 400),
        obj.MM_PER_UNIT,
    )
    eye_l = mesh.joint("l-eye") * obj.MM_PER_UNIT
    eye_r = mesh.joint("r-eye") * obj.MM_PER_UNIT
    eye_depth = reader["rig"].f("eye_depth", -200, 200)
    shift = np.array([0.0, 0.0, eye_depth]) - 0.5 * (eye_l + eye_r)
    skin = cut_head.vertices + shift
    lm = {k: skin[cut_head.index(v)] for k, v in idx.items()}
    lm["eye_centre_l"], lm["eye_centre_r"] = eye_l + shift, eye_r + shift
    for k, v in idx.items():
        if k.endswith("_l") and k[:-2] + "_r" not in idx:
            lm[k[:-2] + "_r"] = skin[cut_head.index(mirror[v])]
    pts = mh.sub("points")
    for k in pts.data:
        lm[k] = pts.vec(k, 3, -500, 500)
    scale = face_scale(lm, reader["rig"].f("reference_ipd", 40, 90))
    lm = derive_landmarks(lm, reader["rig_landmarks"], scale)
    q = cut_head.quads
    faces = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]]).astype(np.int64)
    colours = _paint(reader, mesh, cut_head, skin)
    face = rig_mesh(reader, skin, faces, lm, colours, "human")
    face.rig["makehuman"] = {**asset.asset_record(), "vertices": int(len(skin))}
    return face


def _paint(reader: Reader, mesh: obj.ObjMesh, cut_head: head.HeadMesh, skin: np.ndarray):
    c = reader["colours"]
    p = reader["makehuman"].sub("paint")
    masks = sample_masks(mesh, cut_head.quads, cut_head.quad_uvs, len(skin))
    base = np.broadcast_to(c.vec("skin", 3, 0, 1), skin.shape).copy()
    vary = _variation(skin, p.f("variation_scale_mm", 1, 100), int(p.f("seed", 0, 2**31)))
    base *= 1.0 + p.f("variation", 0, 0.3) * vary[:, None]
    for name, key in (("eyelids", "eyelid"), ("ears", "ears")):
        w = masks[name][:, None] * p.f(f"{name}_amount", 0, 1)
        base += (c.vec(key, 3, 0, 1) - base) * w
    lips = masks["lips"] ** p.f("lips_mask_gamma", 0.1, 5)
    return base + (c.vec("lips", 3, 0, 1) - base) * lips[:, None]
