"""A researcher's own mesh, rigged: landmarks file -> rig TOML -> a posable :class:`Face`.

* **Landmarks file** (TOML): ``[meta] units = "mm" | "cm" | "m" | "in"`` and ``[landmarks]``
  with points in the mesh's own coordinates: ``mouth_corner_l``/``_r`` (the face's own left
  and right), ``upper_lip_inner``/``lower_lip_inner`` (the lips' inner edges at the midline),
  ``upper_lip_outer``/``lower_lip_outer`` (the vermilion borders at the midline),
  ``eye_centre_l``/``_r`` (eyeball centres), ``nose_tip``, ``chin``; optionally
  ``condyle_l``/``_r``, ``upper_incisor_edge``, ``lower_incisor_edge``, ``tragion_l``/``_r``,
  ``gnathion``, ``subnasale`` (else estimated by the recipe's ``[rig_landmarks]`` rules).
* **Normalisation.**  Units are scaled to mm; the rotation is the one that lays the landmarks
  best on the recipe face's (Kabsch; +y up, the face looking toward +z), and the eye centres'
  midpoint goes where lipstim's faces have it (``eye_depth`` mm in front of the head's centre
  plane), so the views frame the face.  The 4x4 transform is recorded in the rig.
* **Rig** (:func:`stimuli.face.rigfile.make_rig`): the normalised landmarks, every derived
  landmark, and the recipe's tables (a built-in face's: muscles by standard name, jaw, lids,
  teeth, tongue, mouth, contact, colours, materials), written as one TOML that can be edited
  by hand.
* **Face** (:func:`build_user_face`): the mesh must have an opening between the lips (a
  boundary loop near the lip landmarks).  lipstim adds the lips' lining, the cavity, teeth on
  arches at the incisor landmarks, a tongue, eyeballs and eyelid shells at the eye centres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from visemes.datafiles import DataTable, load_table
from visemes.errors import LipstimError

UNITS = {"mm": 1.0, "cm": 10.0, "m": 1000.0, "in": 25.4}
REQUIRED = (
    "mouth_corner_l",
    "mouth_corner_r",
    "upper_lip_inner",
    "lower_lip_inner",
    "upper_lip_outer",
    "lower_lip_outer",
    "eye_centre_l",
    "eye_centre_r",
    "nose_tip",
    "chin",
)
OPTIONAL = (
    "condyle_l",
    "condyle_r",
    "tragion_l",
    "tragion_r",
    "upper_incisor_edge",
    "lower_incisor_edge",
    "gnathion",
    "subnasale",
)
RECIPE_TABLES = (
    "eyes",
    "lids",
    "teeth",
    "mouth",
    "tongue",
    "jaw",
    "contact",
    "colours",
    "materials",
    "rig",
    "muscles",
)


def load_mesh(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(vertices, faces, vertex colours or None) of an OBJ, PLY, STL or GLB/glTF file, read
    through trimesh without merging vertices (the lips' two contours may coincide)."""
    import trimesh

    path = Path(path)
    if not path.is_file():
        raise LipstimError(f"mesh {path}: no such file")
    try:
        mesh = trimesh.load(str(path), process=False, force="mesh")
    except Exception as exc:  # trimesh raises many types for bad files
        raise LipstimError(f"mesh {path}: trimesh cannot read it ({exc})") from None
    if not hasattr(mesh, "faces") or len(mesh.faces) == 0:
        raise LipstimError(f"mesh {path}: no triangles; export a triangle mesh (OBJ, PLY, GLB)")
    colours = None
    visual = getattr(mesh, "visual", None)
    if visual is not None and getattr(visual, "kind", None) == "vertex":
        c = np.asarray(visual.vertex_colors, dtype=np.float64)[:, :3] / 255.0
        colours = c**2.2  # files store display-encoded colours; lipstim's albedo is linear
    return (
        np.asarray(mesh.vertices, dtype=np.float64),
        np.asarray(mesh.faces, dtype=np.int64),
        colours,
    )


def read_landmarks(path: str | Path) -> tuple[dict[str, np.ndarray], str]:
    """Points (mesh units) and the units of a landmarks file; errors cite file and key."""
    table = load_table("stimuli.face", Path(path))
    units = table.data.get("meta", {}).get("units", "mm")
    if units not in UNITS:
        raise table.error("meta.units", f"{units!r} is not one of {', '.join(UNITS)}")
    sec = table.data.get("landmarks")
    if not isinstance(sec, dict):
        raise table.error("landmarks", "missing or not a table of name = [x, y, z]")
    out = {}
    for name, value in sec.items():
        if name not in REQUIRED + OPTIONAL:
            raise table.error(
                f"landmarks.{name}", f"unknown landmark; known: {', '.join(REQUIRED + OPTIONAL)}"
            )
        if not (
            isinstance(value, list)
            and len(value) == 3
            and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
            and all(math.isfinite(v) for v in value)
        ):
            raise table.error(f"landmarks.{name}", "must be [x, y, z] (finite numbers)")
        out[name] = np.asarray(value, dtype=np.float64)
    missing = [k for k in REQUIRED if k not in out]
    if missing:
        raise table.error(f"landmarks.{missing[0]}", f"missing; a rig needs {', '.join(missing)}")
    return out, units


def face_frame(
    points: dict[str, np.ndarray], scale: float, canonical: dict[str, np.ndarray]
) -> np.ndarray:
    """4x4 transform from mesh coordinates to lipstim's face frame (mm).

    The rotation is the one that best lays the landmarks on a built-in face's (Kabsch, no
    reflection: a mirrored fit means left and right are swapped); the eye centres' midpoint
    goes where the built-in face has it.  Units are scaled first; no other scaling is done.
    """
    names = [k for k in REQUIRED if k in canonical]
    p = np.stack([points[k] for k in names]) * scale
    q = np.stack([np.asarray(canonical[k], dtype=np.float64) for k in names])
    pc, qc = p - p.mean(axis=0), q - q.mean(axis=0)
    u, _, vt = np.linalg.svd(pc.T @ qc)
    d = np.sign(np.linalg.det(u @ vt))
    rot = (u @ np.diag([1.0, 1.0, d]) @ vt).T
    if d < 0:
        raise LipstimError(
            "landmarks: they fit lipstim's face only mirrored; the _l and _r landmarks are "
            "probably swapped (l is the face's own left, on the viewer's right)"
        )
    mid = 0.5 * (points["eye_centre_l"] + points["eye_centre_r"]) * scale
    mid_c = 0.5 * (np.asarray(canonical["eye_centre_l"]) + np.asarray(canonical["eye_centre_r"]))
    t = np.eye(4)
    t[:3, :3] = rot * scale
    t[:3, 3] = mid_c - rot @ mid
    return t


def apply(transform: np.ndarray, points: np.ndarray) -> np.ndarray:
    p = np.atleast_2d(points)
    return p @ transform[:3, :3].T + transform[:3, 3]


# --- the mouth opening --------------------------------------------------------------------


@dataclass
class Opening:
    loop: np.ndarray  # ordered: right corner, upper half (x ascending), left corner, lower back
    side: np.ndarray  # +1 upper, -1 lower, 0 corners
    upper: np.ndarray  # paired contour vertices (same count as lower)
    lower: np.ndarray


def find_opening(vertices: np.ndarray, faces: np.ndarray, landmarks: dict) -> Opening:
    """The boundary loop between the lips, split at the corners, with paired contours."""
    from stimuli.face.geometry import boundary_loops

    corner_l, corner_r = landmarks["mouth_corner_l"], landmarks["mouth_corner_r"]
    stomion = 0.5 * (landmarks["upper_lip_inner"] + landmarks["lower_lip_inner"])
    width = float(np.linalg.norm(corner_l - corner_r))
    best, best_d = None, np.inf
    for loop in boundary_loops(faces):
        pts = vertices[loop]
        d = np.linalg.norm(pts - stomion, axis=1).min()
        span = np.ptp(pts[:, 0])
        if d < best_d and span > 0.5 * width and span < 2.0 * width:
            best, best_d = loop, d
    if best is None or best_d > 0.25 * width:
        raise LipstimError(
            "mesh: no opening between the lips near the lip landmarks (a boundary loop spanning "
            "the mouth's width); cut the mouth open along the line where the lips meet (the two "
            "edges may coincide) and check upper_lip_inner / lower_lip_inner"
        )
    pts = vertices[best]
    i_l = int(np.argmin(np.linalg.norm(pts - corner_l, axis=1)))
    i_r = int(np.argmin(np.linalg.norm(pts - corner_r, axis=1)))
    loop = np.roll(best, -i_r)
    i_l = (i_l - i_r) % len(best)
    first, second = loop[1:i_l], loop[i_l + 1 :]

    # Which half is the upper lip: the one nearer upper_lip_inner.  Where both are as near
    # (lips that meet on one seam curve), the one whose neighbouring vertices off the loop lie
    # higher: the upper lip's own faces are above its contour.
    on_loop = np.zeros(len(vertices), dtype=bool)
    on_loop[best] = True

    def near(half):
        if half.size == 0:
            return np.inf
        return float(np.linalg.norm(vertices[half] - landmarks["upper_lip_inner"], axis=1).min())

    def lip_height(half):
        touching = np.isin(faces, half).any(axis=1)
        ring = np.unique(faces[touching])
        ring = ring[~on_loop[ring]]
        return float(vertices[ring, 1].mean()) if ring.size else -np.inf

    d_first, d_second = near(first), near(second)
    if abs(d_first - d_second) < 1e-6:
        swap = lip_height(second) > lip_height(first)
    else:
        swap = d_second < d_first
    if swap:
        loop = np.concatenate([[loop[0]], loop[1:][::-1]])
        i_l = len(best) - i_l
        first, second = loop[1:i_l], loop[i_l + 1 :]
    if first.size < 3 or second.size < 3:
        raise LipstimError(
            f"mesh: the mouth opening has {first.size} upper and {second.size} lower contour "
            "vertices between the corners; at least 3 each are needed (check the corner landmarks)"
        )
    side = np.zeros(len(loop))
    side[1 : 1 + first.size] = 1.0
    side[2 + first.size :] = -1.0
    upper, lower = first, second[::-1]
    # Pair the contours by x, monotonically (the shorter one sets the count).
    short, long_ = (upper, lower) if upper.size <= lower.size else (lower, upper)
    xs, xl = vertices[short, 0], vertices[long_, 0]
    picks, start = [], 0
    for k, x in enumerate(xs):
        remaining = short.size - k - 1
        hi = long_.size - remaining
        j = start + int(np.argmin(np.abs(xl[start:hi] - x)))
        picks.append(j)
        start = j + 1
    paired_long = long_[np.asarray(picks)]
    up, lo = (short, paired_long) if upper.size <= lower.size else (paired_long, short)
    return Opening(loop, side, up, lo)


@dataclass(frozen=True)
class _EyePlan:
    eye_radius: float
    centres: dict

    def eye_centre(self, sign: float) -> np.ndarray:
        return self.centres["l" if sign > 0 else "r"]


def build_user_face(table: DataTable):
    """A Face from a rig table (``[meta] kind = "lipstim-rig"``)."""
    from stimuli.face.params import Reader

    reader = Reader(table)
    reader.used.add("meta")
    m = reader["mesh"]
    path = Path(m.s("path"))
    if not path.is_absolute():
        path = Path(table.origin).parent / path
    vertices, faces, file_colours = load_mesh(path)
    transform = np.asarray(m.data.get("transform"), dtype=np.float64)
    m._used.add(m.key("transform"))
    if transform.shape != (4, 4) or not np.all(np.isfinite(transform)):
        raise table.error("mesh.transform", "must be a 4x4 matrix (mesh -> face frame, mm)")
    m.s("units", tuple(UNITS))
    m.f("scale_to_mm", 1e-6, 1e6)
    m.f("eye_depth", -200, 200)
    skin = apply(transform, vertices)
    lm_sec = reader["landmarks"]
    lm = {k: lm_sec.vec(k, 3) for k in lm_sec.data}
    for k in REQUIRED + ("condyle_l", "condyle_r", "upper_incisor_edge", "lower_incisor_edge"):
        if k not in lm:
            raise table.error(f"landmarks.{k}", "missing (lipstim rig writes it; add it by hand)")
    return rig_mesh(reader, skin, faces, lm, file_colours, path.stem)


def rig_mesh(reader, skin, faces, lm, file_colours, name_default: str):
    """A Face from a mesh in lipstim's face frame (mm) with its primary landmarks.

    Shared by a researcher's rig and the MakeHuman talker: finds the mouth opening, adds the
    lining, cavity, teeth, tongue, eyeballs and lids, paints the skin (``file_colours``,
    ``(N, 3)`` linear RGB for the mesh's vertices, or None to paint skin and lips), and
    finishes the rig from the table's recipe tables (``reader``).
    """
    from stimuli.face import eyes, lips, teeth, tongue
    from stimuli.face.builtin import _material
    from stimuli.face.finish import finish
    from stimuli.face.mesh import Part
    from stimuli.face.rig import jaw_weights

    table = reader.table
    opening = find_opening(skin, faces, lm)
    e, c = reader["eyes"], reader["colours"]
    # (every colour is checked; those only the built-in painter uses are simply unused here)
    colours = {k: c.vec(k, 3, 0, 1) for k in c.data}
    # Teeth on arches at the incisor landmarks.
    t = reader["teeth"]
    for key in ("setback", "upper_show", "overjet", "overbite"):
        t.f(key, -30, 30)  # the built-in generator's placement keys: here the landmarks place them
    up_edge, lo_edge = lm["upper_incisor_edge"], lm["lower_incisor_edge"]
    up_v, up_f, up_c, up_box = teeth.build_arch(
        t.sub("upper"), up_edge[1], up_edge[2], True, colours["teeth"]
    )
    lo_v, lo_f, lo_c, lo_box = teeth.build_arch(
        t.sub("lower"), lo_edge[1], lo_edge[2], False, colours["teeth"]
    )
    arches = {"teeth_upper": up_box, "teeth_lower": lo_box}
    n_mesh = len(skin)
    y_s = float(0.5 * (lm["upper_lip_inner"][1] + lm["lower_lip_inner"][1]))
    skin, faces, lining = lips.add_lining(
        skin, faces, opening.loop, opening.side, y_s, arches, reader["mouth"]
    )
    # Which side of the mouth each vertex is on: the lower contour and everything below the
    # line through the contour (beside the corners: below the corners' height).
    contour = opening.loop
    order = np.argsort(skin[contour, 0])
    y_line = np.interp(skin[:, 0], skin[contour[order], 0], skin[contour[order], 1])
    is_lower = skin[:, 1] < y_line - 1e-6
    is_lower[opening.loop[opening.side < 0]] = True
    is_lower[opening.loop[opening.side > 0]] = False
    low_ring = np.repeat(lining.lower_side[None, :], len(lining.rings), 0).ravel()
    up_ring = np.repeat(lining.upper_side[None, :], len(lining.rings), 0).ravel()
    is_lower[n_mesh:] = low_ring
    is_upper = ~is_lower
    is_upper[n_mesh:] = up_ring
    lm.update(
        {
            "mouth_corner_l_index": np.array(
                opening.loop[opening.side == 0][np.argmax(skin[opening.loop[opening.side == 0], 0])]
            ),
            "mouth_corner_r_index": np.array(
                opening.loop[opening.side == 0][np.argmin(skin[opening.loop[opening.side == 0], 0])]
            ),
            "upper_lip_inner_index": np.array(
                opening.upper[np.argmin(np.abs(skin[opening.upper, 0]))]
            ),
            "lower_lip_inner_index": np.array(
                opening.lower[np.argmin(np.abs(skin[opening.upper, 0]))]
            ),
            "upper_lip_contour_index": opening.upper,
            "lower_lip_contour_index": opening.lower,
            "upper_lip_region_index": np.flatnonzero(is_upper),
            "lower_lip_region_index": np.flatnonzero(is_lower),
            "mouth_loop_index": lining.loop,
            "lining_rings_index": lining.rings,
        }
    )
    for key in ("upper_lip_outer", "lower_lip_outer", "nose_tip", "chin"):
        lm[f"{key}_index"] = np.array(
            int(np.argmin(np.linalg.norm(skin[:n_mesh] - lm[key], axis=1)))
        )
    j = reader["jaw"]
    skin_w = jaw_weights(skin, is_lower, lm, j)
    for key in ("condyle_inset", "condyle_below_tragion", "condyle_forward"):
        j.f(key, -50, 50)  # the built-in generator's keys: here the condyle landmarks are given
    tg, tongue_col = tongue.build_tongue(
        reader["tongue"], lm, arches, lo_v, colours["tongue"], colours["tongue_under"]
    )
    cavity = lips.build_cavity(
        skin, lining, skin_w, y_s, arches, reader["mouth"], colours, float(tg.vertices[:, 2].min())
    )
    # Eyes at the eye-centre landmarks, lids on them.
    radius = e.f("radius", 8, 16)
    fis = eyes.Fissure(
        u_medial=e.f("medial_canthus_u", -30, 0),
        u_lateral=e.f("lateral_canthus_u", 0, 30),
        v_medial=e.f("medial_canthus_y", -6, 6),
        v_lateral=e.f("lateral_canthus_y", -6, 8),
        upper=e.f("upper_border_y", 2, 14)
        - 0.5 * (e.f("medial_canthus_y", -6, 6) + e.f("lateral_canthus_y", -6, 8)),
        lower=-e.f("lower_border_y", -14, -2)
        + 0.5 * (e.f("medial_canthus_y", -6, 6) + e.f("lateral_canthus_y", -6, 8)),
        upper_peak=e.f("upper_peak", 0.2, 0.8),
        lower_peak=e.f("lower_peak", 0.2, 0.8),
        upper_fullness=e.f("upper_fullness", 0.3, 3.0),
        lower_fullness=e.f("lower_fullness", 0.3, 3.0),
    )
    for key in ("lid_thickness", "lid_ramp", "blend_start", "blend_end", "canthus_depth"):
        e.f(key, 0, 30)  # skin carving keys of the generator: a user's mesh keeps its own lids
    plan = _EyePlan(radius, {"l": lm["eye_centre_l"], "r": lm["eye_centre_r"]})
    ev = eyes.build_eyes(plan, reader, fis)
    # Skin colour: the file's own vertex colours, else skin with the lips painted near the
    # opening (within the vermilion heights of the contours).
    if file_colours is not None and len(file_colours) == n_mesh:
        skin_col = np.vstack([file_colours, np.zeros((len(skin) - n_mesh, 3))])
    else:
        skin_col = np.broadcast_to(colours["skin"], skin.shape).copy()
        d = np.min(np.linalg.norm(skin[:, None, :2] - skin[None, contour, :2], axis=2), axis=1)
        lips_h = 0.5 * (
            np.linalg.norm(lm["upper_lip_outer"] - lm["upper_lip_inner"])
            + np.linalg.norm(lm["lower_lip_outer"] - lm["lower_lip_inner"])
        )
        skin_col[d < lips_h] = colours["lips"]
    depth = np.repeat(np.arange(1, len(lining.rings) + 1) / len(lining.rings), lining.loop.size)
    skin_col[n_mesh:] = (
        colours["lips"] + (colours["lining"] - colours["lips"]) * depth[:, None] ** 0.7
    )

    def part(name, verts, f, col, material):
        verts = np.asarray(verts, dtype=np.float64)
        colour = np.broadcast_to(np.asarray(col, dtype=np.float64), verts.shape).copy()
        return Part(name, verts, np.asarray(f, dtype=np.int64), colour, _material(reader, material))

    parts = {
        "skin": part("skin", skin, faces, skin_col, "skin"),
        "eyes": part("eyes", ev.ball_vertices, ev.ball_faces, ev.ball_colours, "eyes"),
        "eyelids": part("eyelids", ev.lid_vertices, ev.lid_faces, ev.lid_colours, "skin"),
        "mouth": part("mouth", cavity.vertices, cavity.faces, cavity.colours, "mouth"),
        "teeth_upper": part("teeth_upper", up_v, up_f, up_c, "teeth"),
        "teeth_lower": part("teeth_lower", lo_v, lo_f, lo_c, "teeth"),
        "tongue": part("tongue", tg.vertices, tg.faces, tongue_col, "tongue"),
    }
    info = {
        "jaw_pivot": 0.5 * (lm["condyle_l"] + lm["condyle_r"]),
        "jaw_axis": (lm["condyle_l"] - lm["condyle_r"])
        / np.linalg.norm(lm["condyle_l"] - lm["condyle_r"]),
        "jaw_weights": {
            "skin": skin_w,
            "mouth": cavity.weights,
            "teeth_lower": np.ones(len(lo_v)),
            "tongue": np.ones(len(tg.vertices)),
        },
        "teeth_arches": arches,
        "lining": lining,
        "cavity": cavity,
        "tongue": tg,
        "eyes": ev,
    }
    reader.used.add("rig_landmarks")
    table.data.setdefault("rig_landmarks", {})
    return finish(reader, parts, lm, info, name_default=name_default)
