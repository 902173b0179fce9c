"""The built-in parametric face: a deterministic head generated from a face TOML.

In the tradition of Parke's parametric face (Parke 1982), with proportions from Farkas (1994)
norms (Farkas 1994).  The steps, each in its own module:

1. :mod:`~stimuli.face.conformation`: the landmark plan from the anthropometric measures;
2. :mod:`~stimuli.face.head`: the base head, face, jaw and neck surface on a ray grid;
3. :mod:`~stimuli.face.features`: nose, lips, folds, brow ridge, cheekbones;
4. :mod:`~stimuli.face.eyes`: the palpebral fissures carved around the eyeballs, eyelids;
5. :mod:`~stimuli.face.lips`: the mouth slit, the lips' lining and the oral cavity;
6. :mod:`~stimuli.face.teeth`, :mod:`~stimuli.face.tongue`, :mod:`~stimuli.face.ears`;
7. :mod:`~stimuli.face.paint`: skin colours.

The same file always gives the same mesh, vertex for vertex.
"""

from __future__ import annotations

import numpy as np

from stimuli.face import ears, eyes, features, head, lips, paint, teeth, tongue
from stimuli.face.conformation import make_plan
from stimuli.face.mesh import Part, vertex_normals, vertex_normals_operator
from stimuli.face.params import Reader
from stimuli.face.rig import jaw_weights
from visemes.datafiles import DataTable


def _material(reader: Reader, name: str) -> dict:
    m = reader["materials"].sub(name)
    return {"roughness": m.f("roughness", 0, 1), "metallic": m.f("metallic", 0, 1)}


def build_head(table: DataTable, reader: Reader | None = None):
    """Generate the face's parts, landmarks and the rest of what its rig needs.

    Returns
    -------
    parts : dict name -> Part
        ``skin``, ``eyes``, ``eyelids``, ``mouth`` (the cavity), ``teeth_upper``,
        ``teeth_lower``, ``tongue``, ``ears``.
    landmarks : dict name -> ndarray
        Points (mm) and ``*_index`` entries (skin vertex indices; see docs/faces.md).
    info : dict
        ``plan``, ``teeth_arches`` (the swept boxes), ``jaw_weights`` per part, ``lining``,
        ``cavity``, ``tongue``, ``eyes`` and ``lower_region`` (skin vertices below the slit).
    """
    reader = reader or Reader(table)
    plan = make_plan(reader)
    shape = head.head_shape(plan, reader["head"])
    grid = head.sample_grid(shape, plan, reader)
    rows, cols = grid.rows, grid.cols
    faces = head.grid_faces(rows, cols)
    op = vertex_normals_operator(len(grid.points), faces)
    normals = vertex_normals(grid.points, faces, op).astype(np.float64)
    midline = features.Midline(grid.points, normals, np.arange(rows) * cols + cols // 2)
    disp = features.displacement(plan, reader, grid.points, normals, midline)
    # Features push horizontally (the normal without its y part), so every landmark keeps
    # its planned height: the mouth slit stays exactly at the stomion.
    push = normals * [1.0, 0.0, 1.0]
    push /= np.maximum(np.linalg.norm(push, axis=1, keepdims=True), 1e-6)
    skin = grid.points + push * disp[:, None]
    fis = eyes.fissure(plan, reader)
    carved = eyes.carve_skin(skin, plan, reader, fis)
    # Row of every grid vertex, before the slit and caps add more.
    n_grid = rows * cols
    grid_row = np.arange(n_grid) // cols

    # --- mouth slit and caps ------------------------------------------------------------------
    skin, faces, slit = lips.cut_slit(
        carved, faces, rows, cols, grid.mouth_row, plan.mouth_half_width
    )
    # Positions in the features' own domain (the base surface), for painting.
    base = np.vstack([grid.points, grid.points[slit.upper]])
    nrm_all = np.vstack([normals, normals[slit.upper]])
    top_ring = (rows - 1) * cols + np.arange(cols)
    bottom_ring = np.arange(cols)
    apex_top, apex_bottom = len(skin), len(skin) + 1
    skin = np.vstack(
        [skin, skin[top_ring].mean(axis=0) + [0, 0.5, 0], skin[bottom_ring].mean(axis=0)]
    )
    base = np.vstack([base, skin[-2:]])
    nrm_all = np.vstack([nrm_all, [[0, 1.0, 0], [0, -1.0, 0]]])
    faces = np.vstack(
        [
            faces,
            head.cap_faces(top_ring, apex_top, True),
            head.cap_faces(bottom_ring, apex_bottom, False),
        ]
    )

    # --- teeth ---------------------------------------------------------------------------------
    t = reader["teeth"]
    y_s = plan.y_stomion
    centre_slit = slit.upper[np.argmin(np.abs(skin[slit.upper, 0]))]
    z_lip = float(skin[centre_slit, 2])
    z_up = z_lip - t.f("setback", -15, 30)
    y_up = y_s - t.f("upper_show", -3, 6)
    colours = {
        k: reader["colours"].vec(k, 3, 0, 1)
        for k in ("teeth", "mouth", "gums", "tongue", "tongue_under", "lips", "lining")
    }
    up_v, up_f, up_c, up_box = teeth.build_arch(t.sub("upper"), y_up, z_up, True, colours["teeth"])
    z_lo = z_up - t.f("overjet", 0, 10)
    y_lo = y_up + t.f("overbite", -3, 6)
    lo_v, lo_f, lo_c, lo_box = teeth.build_arch(t.sub("lower"), y_lo, z_lo, False, colours["teeth"])
    arches = {"teeth_upper": up_box, "teeth_lower": lo_box}

    # --- lips' lining, then which side of the slit each skin vertex is on -----------------------
    n_before = len(skin)
    mouth = reader["mouth"]
    loop, side = lips.slit_loop(slit)
    skin, faces, lining = lips.add_lining(skin, faces, loop, side, y_s, arches, mouth)
    n_lining = len(skin) - n_before
    lining_side = np.repeat(lining.upper_side[None, :], len(lining.rings), 0).ravel()
    lining_low = np.repeat(lining.lower_side[None, :], len(lining.rings), 0).ravel()
    is_lower = np.zeros(len(skin), dtype=bool)
    is_lower[slit.lower] = True
    is_lower[:n_grid] = grid_row < grid.mouth_row
    is_lower[n_before:] = lining_low
    is_upper = np.zeros(len(skin), dtype=bool)
    is_upper[:n_grid] = grid_row > grid.mouth_row
    is_upper[slit.upper] = True
    is_upper[n_before:] = lining_side
    # Rest positions on the base surface (for painting) for the lining: their own.
    base = np.vstack([base, skin[n_before:]])
    nrm_all = np.vstack([nrm_all, np.tile([0, 0, 1.0], (n_lining, 1))])

    # --- landmarks -------------------------------------------------------------------------------
    ear_y, ear_z = ears.tragion(plan, reader)
    j = reader["jaw"]
    landmarks = _landmarks(
        plan,
        skin,
        slit,
        lining,
        centre_slit,
        y_up,
        z_up,
        y_lo,
        z_lo,
        up_box,
        lo_box,
        is_upper,
        is_lower,
    )
    ev = eyes.build_eyes(plan, reader, fis)
    ear_v, ear_f, ear_c, tragi = ears.build_ears(plan, reader, carved)
    for side, sgn in (("l", 1.0), ("r", -1.0)):
        landmarks[f"eye_centre_{side}"] = ev.centres[side]
        landmarks[f"tragion_{side}"] = tragi[side]
        landmarks[f"condyle_{side}"] = tragi[side] + [
            -sgn * j.f("condyle_inset", 0, 40),
            -j.f("condyle_below_tragion", -20, 20),
            j.f("condyle_forward", -20, 30),
        ]
    pivot = 0.5 * (landmarks["condyle_l"] + landmarks["condyle_r"])
    axis = np.array([1.0, 0.0, 0.0])

    # --- jaw weights, cavity, tongue ------------------------------------------------------------
    skin_w = jaw_weights(skin, is_lower, landmarks, j)
    tg, tongue_col = tongue.build_tongue(
        reader["tongue"], landmarks, arches, lo_v, colours["tongue"], colours["tongue_under"]
    )
    back = float(tg.vertices[:, 2].min())
    cavity = lips.build_cavity(skin, lining, skin_w, y_s, arches, mouth, colours, back)
    landmarks["tongue_tip"] = tg.vertices[tg.tip_index]

    # --- colours --------------------------------------------------------------------------------
    skin_col, skin_lips = paint.paint_skin(plan, reader, skin, base, nrm_all, fis)
    depth = np.zeros(len(skin))
    depth[n_before:] = np.repeat(
        np.arange(1, len(lining.rings) + 1) / len(lining.rings), lining.loop.size
    )
    lining_col = (
        colours["lips"]
        + (colours["lining"] - colours["lips"]) * np.clip(depth, 0, 1)[:, None] ** 0.7
    )
    skin_col[n_before:] = lining_col[n_before:]
    skin_lips[n_before:] = 1.0  # the inner lining is wet lip surface all the way in

    def part(name, verts, f, col, material, lip_weights=None):
        verts = np.asarray(verts, dtype=np.float64)
        colour = np.broadcast_to(np.asarray(col, dtype=np.float64), verts.shape).copy()
        faces_ = np.asarray(f, dtype=np.int64)
        return Part(name, verts, faces_, colour, _material(reader, material), lip_weights)

    parts = {
        "skin": part("skin", skin, faces, skin_col, "skin", skin_lips),
        "eyes": part("eyes", ev.ball_vertices, ev.ball_faces, ev.ball_colours, "eyes"),
        "eyelids": part("eyelids", ev.lid_vertices, ev.lid_faces, ev.lid_colours, "skin"),
        "mouth": part("mouth", cavity.vertices, cavity.faces, cavity.colours, "mouth"),
        "teeth_upper": part("teeth_upper", up_v, up_f, up_c, "teeth"),
        "teeth_lower": part("teeth_lower", lo_v, lo_f, lo_c, "teeth"),
        "tongue": part("tongue", tg.vertices, tg.faces, tongue_col, "tongue"),
        "ears": part("ears", ear_v, ear_f, ear_c, "skin"),
    }
    weights = {
        "skin": skin_w,
        "mouth": cavity.weights,
        "teeth_lower": np.ones(len(lo_v)),
        "tongue": np.ones(len(tg.vertices)),
    }
    info = {
        "plan": plan,
        "jaw_pivot": pivot,
        "jaw_axis": axis,
        "jaw_weights": weights,
        "teeth_arches": arches,
        "lining": lining,
        "cavity": cavity,
        "tongue": tg,
        "eyes": ev,
        "reader": reader,
    }
    return parts, landmarks, info


def _landmarks(
    plan,
    skin,
    slit,
    lining,
    centre_slit,
    y_up,
    z_up,
    y_lo,
    z_lo,
    up_box,
    lo_box,
    is_upper,
    is_lower,
):
    """Skin landmarks by index and as points; the incisor edges at the midline."""
    mid = np.flatnonzero(np.abs(skin[:, 0]) < 0.05)
    front = mid[skin[mid, 2] > 0]

    def nearest_y(y):
        return int(front[np.argmin(np.abs(skin[front, 1] - y) - 1e-3 * skin[front, 2])])

    lower_inner = slit.lower[np.flatnonzero(slit.upper == centre_slit)[0]]
    chin_i = int(
        front[
            np.argmax(skin[front, 2] - 1e3 * (np.abs(skin[front, 1] - (plan.y_gnathion + 10)) > 12))
        ]
    )
    nose_i = int(front[np.argmax(skin[front, 2])])
    lm = {
        "mouth_corner_l_index": np.array(slit.corner_l),
        "mouth_corner_r_index": np.array(slit.corner_r),
        "upper_lip_inner_index": np.array(centre_slit),
        "lower_lip_inner_index": np.array(lower_inner),
        "upper_lip_outer_index": np.array(nearest_y(plan.y_stomion + plan.upper_vermilion)),
        "lower_lip_outer_index": np.array(nearest_y(plan.y_stomion - plan.lower_vermilion)),
        "nose_tip_index": np.array(nose_i),
        "chin_index": np.array(chin_i),
        "upper_lip_contour_index": slit.upper.copy(),
        "lower_lip_contour_index": slit.lower.copy(),
        "upper_lip_region_index": np.flatnonzero(is_upper),
        "lower_lip_region_index": np.flatnonzero(is_lower),
        "mouth_loop_index": lining.loop.copy(),
        "lining_rings_index": lining.rings.copy(),
        "upper_incisor_edge": np.array([0.0, y_up, z_up]),
        "lower_incisor_edge": np.array([0.0, lo_box["y_top"], z_lo]),
    }
    for key in (
        "mouth_corner_l",
        "mouth_corner_r",
        "upper_lip_inner",
        "lower_lip_inner",
        "upper_lip_outer",
        "lower_lip_outer",
        "nose_tip",
        "chin",
    ):
        lm[key] = skin[int(lm[f"{key}_index"])].copy()
    lm["subnasale"] = skin[nearest_y(plan.y_subnasale)].copy()
    lm["nasion"] = skin[nearest_y(plan.y_nasion)].copy()
    lm["gnathion"] = skin[nearest_y(plan.y_gnathion)].copy()
    return lm
