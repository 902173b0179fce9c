"""The built-in parametric face: a deterministic head mesh generated from conformation numbers.

In the tradition of Parke's parametric face (Parke 1982): a smooth head surface (an
ellipsoid in latitude/longitude rows) shaped by Gaussian displacement fields placed at
anthropometric landmarks (Farkas 1994 norms, design §7), with

* a mouth slit along one row, whose upper and lower edges are separate vertices, so the jaw
  really opens the lips;
* an inner mouth cavity (seen from inside), upper teeth fixed to the skull, lower teeth and a
  tongue that ride the jaw;
* eyeballs with iris and pupil.

All numbers come from ``stimuli/face/data/<name>.toml``.  The same file always gives the same
mesh, vertex for vertex.
"""

from __future__ import annotations

import numpy as np

from stimuli.face.mesh import Part
from visemes.datafiles import DataTable


def _smoothstep(e0: float, e1: float, x: np.ndarray) -> np.ndarray:
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _gauss(p: np.ndarray, centre, sigma) -> np.ndarray:
    d = (p[:, : len(centre)] - np.asarray(centre)) / np.asarray(sigma)
    return np.exp(-0.5 * np.sum(d * d, axis=1))


def _row_angles(n_rows: int, phi_focus: list[tuple[float, float, float]]) -> np.ndarray:
    """Latitudes from chin pole to crown pole, denser near the given (phi, width, gain)."""
    lo, hi = -np.pi / 2 + 0.03, np.pi / 2 - 0.03
    fine = np.linspace(lo, hi, 4001)
    density = np.ones_like(fine)
    for phi0, width, gain in phi_focus:
        density += gain * np.exp(-(((fine - phi0) / width) ** 2))
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (density[1:] + density[:-1]))])
    cdf /= cdf[-1]
    return np.interp(np.linspace(0, 1, n_rows), cdf, fine)


def _grid_faces(n_rows: int, n_cols: int) -> np.ndarray:
    """Quads between rows j, j+1 and columns i, i+1 (wrapping), as two triangles each."""
    j, i = np.meshgrid(np.arange(n_rows - 1), np.arange(n_cols), indexing="ij")
    a = j * n_cols + i
    b = j * n_cols + (i + 1) % n_cols
    c = (j + 1) * n_cols + (i + 1) % n_cols
    d = (j + 1) * n_cols + i
    # Counter-clockwise seen from outside (+z at the front, rows going up).
    return np.stack([np.stack([a, b, c], -1), np.stack([a, c, d], -1)], axis=2).reshape(-1, 3)


def _ellipsoid(centre, radii, subdivisions: int, inward: bool = False) -> tuple[np.ndarray, ...]:
    """A UV ellipsoid (deterministic), faces wound outward or inward."""
    n_lat, n_lon = 8 * subdivisions, 16 * subdivisions
    phi = np.linspace(-np.pi / 2, np.pi / 2, n_lat + 1)[1:-1]
    lam = np.linspace(-np.pi, np.pi, n_lon, endpoint=False)
    P, L = np.meshgrid(phi, lam, indexing="ij")
    unit = np.stack([np.cos(P) * np.sin(L), np.sin(P), np.cos(P) * np.cos(L)], -1).reshape(-1, 3)
    n_ring = len(unit)
    unit = np.vstack([unit, [[0.0, -1.0, 0.0], [0.0, 1.0, 0.0]]])
    faces = _grid_faces(len(phi), n_lon)
    bottom, top = n_ring, n_ring + 1
    ring0 = np.arange(n_lon)
    ringn = (len(phi) - 1) * n_lon + np.arange(n_lon)
    caps = [
        np.stack([np.full(n_lon, bottom), (ring0 + 1) % n_lon, ring0], -1),
        np.stack([np.full(n_lon, top), ringn, (ringn - ringn[0] + 1) % n_lon + ringn[0]], -1),
    ]
    faces = np.vstack([faces, *caps])
    if inward:
        faces = faces[:, ::-1]
    return unit * np.asarray(radii) + np.asarray(centre), unit, faces


def _arch(cfg: dict, y_top: float, y_bottom: float, z_front: float, n: int = 40) -> tuple:
    """A rounded slab of teeth along a parabolic arch, as a closed tube of quads."""
    half = cfg["arch_width"] / 2
    x = half * np.sin(np.linspace(-np.pi / 2, np.pi / 2, n))
    z = z_front - cfg["arch_depth"] * (x / half) ** 2
    dz = np.gradient(z, x)
    normal = np.stack([-dz, np.ones_like(dz)], -1)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    t = cfg["thickness"]
    rings = []
    for off, y in ((0.0, y_top), (0.0, y_bottom), (-t, y_bottom), (-t, y_top)):
        rings.append(np.stack([x + off * normal[:, 0], np.full(n, y), z + off * normal[:, 1]], -1))
    verts = np.vstack(rings)
    faces = []
    for r in range(4):
        a, b = r * n, ((r + 1) % 4) * n
        for k in range(n - 1):
            faces += [[a + k, b + k, b + k + 1], [a + k, b + k + 1, a + k + 1]]
    # Close the two ends.
    for k in (0, n - 1):
        quad = [r * n + k for r in range(4)]
        tri = [[quad[0], quad[2], quad[1]], [quad[0], quad[3], quad[2]]]
        faces += tri if k == 0 else [f[::-1] for f in tri]
    return verts, np.asarray(faces, dtype=np.int64)


def build_head(table: DataTable) -> tuple[dict[str, Part], dict[str, np.ndarray], dict]:
    """Generate the face's parts, landmarks and per-part jaw weights.

    Returns
    -------
    parts : dict name -> Part
        ``skin``, ``eyes``, ``mouth`` (cavity), ``teeth_upper``, ``teeth_lower``, ``tongue``.
    landmarks : dict name -> (3,) float64 mm
        Points, plus ``*_index`` entries (skin vertex indices) for the lip contour and for
        the skin above (``upper_lip_region_index``) and below (``lower_lip_region_index``) the
        mouth slit.
    info : dict
        ``jaw_pivot`` (3,), ``jaw_axis`` (3,), ``jaw_weights`` {part: (N,) float64},
        ``teeth_arches`` {part: the rest-pose swept box of :func:`_arch` as ``half_width``,
        ``depth``, ``thickness``, ``y_top``, ``y_bottom``, ``z_front`` (mm)}.
    """
    d = table.data
    head, eyes, nose = d["head"], d["eyes"], d["nose"]
    mouth, chin, jaw, teeth = d["mouth"], d["chin"], d["jaw"], d["teeth"]
    colours = {k: np.asarray(v, dtype=np.float64) for k, v in d["colours"].items()}
    n_cols, n_rows = int(d["mesh"]["columns"]), int(d["mesh"]["rows"])
    a, c = head["half_width"], head["half_depth"]
    b_up, b_dn = head["half_height_up"], head["half_height_down"]
    y_m = mouth["y"]
    hw = mouth["width"] / 2

    # --- rows and columns -----------------------------------------------------------------
    phi_m = np.arcsin(y_m / b_dn)
    rows = _row_angles(n_rows, [(phi_m, 0.18, 5.0), (0.0, 0.35, 1.5), (np.arcsin(-0.45), 0.3, 1.0)])
    j_m = int(np.argmin(np.abs(rows - phi_m)))
    rows[j_m] = phi_m
    u = -1.0 + 2.0 * np.arange(n_cols) / n_cols
    theta = np.pi * (0.3 * u + 0.7 * u**3)
    P, T = np.meshgrid(rows, theta, indexing="ij")
    sinp = np.sin(P)
    y = np.where(sinp >= 0, b_up, b_dn) * sinp
    x = a * np.cos(P) * np.sin(T)
    z = c * np.cos(P) * np.cos(T)
    base = np.stack([x, y, z], -1).reshape(-1, 3)

    # Lower face narrower (mandible), then landmark displacement fields along the normal.
    taper = 1.0 - head["jaw_taper"] * _smoothstep(eyes["y"] - 20, chin["y"], base[:, 1])
    base[:, 0] *= taper
    b_row = np.where(base[:, 1] >= 0, b_up, b_dn)
    normal = base / np.stack([np.full(len(base), a * a), b_row**2, np.full(len(base), c * c)], -1)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    front = _smoothstep(0.0, 40.0, base[:, 2])
    ex, ey = eyes["spacing"] / 2, eyes["y"]
    ny, nw = nose["tip_y"], nose["width"]
    lip_up = y_m + mouth["upper_lip_height"] / 2
    lip_dn = y_m - mouth["lower_lip_height"] / 2
    bump = (
        0.55 * nose["protrusion"] * _gauss(base, (0, (ey + ny) / 2 - 4), (7.5, 17))
        + 0.6 * nose["protrusion"] * _gauss(base, (0, ny + 3), (9, 8))
        + 0.25
        * nose["protrusion"]
        * (_gauss(base, (nw / 2 - 3, ny + 1), (6, 6)) + _gauss(base, (-nw / 2 + 3, ny + 1), (6, 6)))
        - 10.0 * (_gauss(base, (ex, ey), (13, 6.5)) + _gauss(base, (-ex, ey), (13, 6.5)))
        + 4.0
        * (_gauss(base, (ex - 2, ey + 17), (17, 5)) + _gauss(base, (-ex + 2, ey + 17), (17, 5)))
        + 5.0
        * (_gauss(base, (ex + 14, ey - 24), (13, 11)) + _gauss(base, (-ex - 14, ey - 24), (13, 11)))
        + mouth["lip_fullness"] * _gauss(base, (0, lip_up), (hw * 0.62, 4.5))
        + mouth["lip_fullness"] * _gauss(base, (0, lip_dn), (hw * 0.55, 5.0))
        + 8.0 * _gauss(base, (0, y_m - 6), (hw * 0.9, 22))
        + chin["forward"] * _gauss(base, (0, chin["y"] + 6), (17, 13))
        - 1.5 * _gauss(base, (0, y_m), (hw * 0.8, 1.6))
    ) * front
    ears = 12.0 * (
        _gauss(base, (a * 0.98, ey - 14, 2), (6, 24, 11))
        + _gauss(base, (-a * 0.98, ey - 14, 2), (6, 24, 11))
    )
    skin = base + normal * (bump + ears)[:, None]

    # --- the mouth slit: duplicate the stomion row's vertices inside the mouth ----------------
    row = j_m * n_cols + np.arange(n_cols)
    inside = (np.abs(skin[row, 0]) < hw) & (skin[row, 2] > 0)
    slit = row[inside]
    corner_l = row[np.flatnonzero(inside).max() + 1]
    corner_r = row[np.flatnonzero(inside).min() - 1]
    dup = {int(v): len(skin) + k for k, v in enumerate(slit)}
    skin = np.vstack([skin, skin[slit]])
    faces = _grid_faces(n_rows, n_cols)
    lower = np.repeat(np.arange(n_rows - 1), 2 * n_cols) == j_m - 1  # faces just below the row
    sub = faces[lower]
    faces[lower] = np.vectorize(lambda v: dup.get(int(v), v))(sub)
    # Pole caps.
    poles = np.array([[0.0, -b_dn * 0.999, 0.0], [0.0, b_up * 0.999, 0.0]])
    bottom, top = len(skin), len(skin) + 1
    skin = np.vstack([skin, poles])
    ring0 = np.arange(n_cols)
    ringn = (n_rows - 1) * n_cols + np.arange(n_cols)
    faces = np.vstack(
        [
            faces,
            np.stack([np.full(n_cols, bottom), (ring0 + 1) % n_cols, ring0], -1),
            np.stack([np.full(n_cols, top), ringn, (ringn - ringn[0] + 1) % n_cols + ringn[0]], -1),
        ]
    )
    # Surface coordinates before displacement: the slit row lies exactly at y = y_m there.
    base_all = np.vstack([base, base[slit], poles])
    is_lower_lip = np.zeros(len(skin), dtype=bool)
    is_lower_lip[list(dup.values())] = True
    grid_row = np.full(len(skin), -1)
    grid_row[: n_rows * n_cols] = np.arange(n_rows * n_cols) // n_cols
    above_slit = grid_row > j_m
    below_slit = ((grid_row >= 0) & (grid_row < j_m)) | is_lower_lip
    centre_col = slit[np.argmin(np.abs(skin[slit, 0]))]

    # --- colours ------------------------------------------------------------------------------
    sx, sy = base_all[:, 0], base_all[:, 1]
    dy = sy - y_m
    height = np.where(dy >= 0, mouth["upper_lip_height"], mouth["lower_lip_height"])
    height = np.where(is_lower_lip, mouth["lower_lip_height"], height)
    r = (sx / (hw + 2.0)) ** 2 + (dy / height) ** 2
    lipness = (1.0 - _smoothstep(0.75, 1.05, r)) * (skin[:, 2] > 0)
    brow = sum(_gauss(skin, (s * (ex + 2), ey + 18), (14, 2.8)) * (skin[:, 2] > 0) for s in (1, -1))
    skin_col = colours["skin"] * (1 - lipness[:, None]) + colours["lips"] * lipness[:, None]
    skin_col = (
        skin_col * (1 - np.clip(brow, 0, 1)[:, None])
        + colours["brows"] * np.clip(brow, 0, 1)[:, None]
    )

    # --- jaw weights: 0 above the lips, 1 from blend_mm below, fading toward the neck ----------
    corner_factor = _smoothstep(0.0, 10.0, hw - np.abs(sx))
    # Below the lips (and on the lower lip's edge) the jaw's weight is 1 straight away inside
    # the mouth's width; beside the corners it rises gradually, so the cheeks stretch.
    below = is_lower_lip | (sy < y_m)
    y_eff = sy - np.where(below, jaw["blend_mm"] * corner_factor, 0.0)

    def jaw_weight(p: np.ndarray, y_eff: np.ndarray) -> np.ndarray:
        return _smoothstep(y_m, y_m - jaw["blend_mm"], y_eff) * _smoothstep(-25.0, 25.0, p[:, 2])

    skin_w = jaw_weight(base_all, y_eff)

    # --- eyes ---------------------------------------------------------------------------------
    eye_parts, eye_col, eye_faces, eye_centres = [], [], [], {}
    for side, sgn in (("l", 1.0), ("r", -1.0)):
        near = np.argmin(np.sum((skin[:, :2] - [sgn * ex, ey]) ** 2, axis=1) - 1e-3 * skin[:, 2])
        centre = np.array([sgn * ex, ey, skin[near, 2] + eyes["protrusion"] - eyes["radius"]])
        eye_centres[side] = centre
        v, unit, f = _ellipsoid(centre, [eyes["radius"]] * 3, 3)
        ang = np.arcsin(np.clip(np.hypot(unit[:, 0], unit[:, 1]), 0, 1)) * (
            unit[:, 2] > 0
        ) + np.pi * (unit[:, 2] <= 0)
        iris = 1 - _smoothstep(
            0.9,
            1.1,
            eyes["radius"] * np.sin(ang) / eyes["iris_radius"] * (ang < 1.2) + 2 * (ang >= 1.2),
        )
        pupil = 1 - _smoothstep(
            0.8,
            1.2,
            eyes["radius"] * np.sin(ang) / eyes["pupil_radius"] * (ang < 1.2) + 2 * (ang >= 1.2),
        )
        col = colours["sclera"] * (1 - iris[:, None]) + colours["iris"] * iris[:, None]
        col = col * (1 - pupil[:, None]) + colours["pupil"] * pupil[:, None]
        eye_faces.append(f + sum(len(p) for p in eye_parts))
        eye_parts.append(v)
        eye_col.append(col)

    # --- inner mouth, teeth, tongue -----------------------------------------------------------
    z_lip = float(skin[centre_col, 2])
    y_s = float(skin[centre_col, 1])  # the stomion as displaced
    z_teeth = z_lip - mouth["lip_fullness"] - teeth["setback"]
    cav_v, _, cav_f = _ellipsoid((0, y_s - 4, z_teeth - 16), (hw * 0.62, 22, 26), 3, inward=True)
    up_box = (y_s + teeth["height"] - teeth["upper_show"], y_s - teeth["upper_show"], z_teeth)
    up_v, up_f = _arch(teeth, *up_box)
    lo_top = y_s - teeth["upper_show"] + 2.0
    lo_box = (lo_top, lo_top - teeth["height"], z_teeth - teeth["thickness"] - 0.5)
    lo_v, lo_f = _arch(teeth, *lo_box)
    # The swept boxes the arches are built from (rest pose), for the contact constraint.
    arches = {
        name: {
            "half_width": teeth["arch_width"] / 2,
            "depth": teeth["arch_depth"],
            "thickness": teeth["thickness"],
            "y_top": box[0],
            "y_bottom": box[1],
            "z_front": box[2],
        }
        for name, box in (("teeth_upper", up_box), ("teeth_lower", lo_box))
    }
    to_v, _, to_f = _ellipsoid((0, y_s - 15, z_teeth - 30), (hw * 0.42, 6, 18), 2)

    def part(name, verts, f, col, material):
        verts = np.asarray(verts, dtype=np.float64)
        colour = np.broadcast_to(np.asarray(col, dtype=np.float64), verts.shape).copy()
        return Part(name, verts, np.asarray(f, dtype=np.int64), colour, d["materials"][material])

    parts = {
        "skin": part("skin", skin, faces, skin_col, "skin"),
        "eyes": part(
            "eyes", np.vstack(eye_parts), np.vstack(eye_faces), np.vstack(eye_col), "eyes"
        ),
        "mouth": part("mouth", cav_v, cav_f, colours["mouth"], "mouth"),
        "teeth_upper": part("teeth_upper", up_v, up_f, colours["teeth"], "teeth"),
        "teeth_lower": part("teeth_lower", lo_v, lo_f, colours["teeth"], "teeth"),
        "tongue": part("tongue", to_v, to_f, colours["tongue"], "tongue"),
    }
    upper_outer = int(
        np.argmin(
            np.abs(skin[: n_rows * n_cols, 0])
            + np.abs(skin[: n_rows * n_cols, 1] - (y_m + mouth["upper_lip_height"])) * 2
            - 0.01 * skin[: n_rows * n_cols, 2]
        )
    )
    lower_outer = int(
        np.argmin(
            np.abs(skin[: n_rows * n_cols, 0])
            + np.abs(skin[: n_rows * n_cols, 1] - (y_m - mouth["lower_lip_height"])) * 2
            - 0.01 * skin[: n_rows * n_cols, 2]
        )
    )
    chin_i = int(
        np.argmax(
            skin[:, 2]
            - 1e3 * (np.abs(skin[:, 0]) > 3)
            - 1e3 * (skin[:, 1] > chin["y"] + 15)
            - 1e3 * (skin[:, 1] < chin["y"] - 15)
        )
    )
    nose_i = int(np.argmax(skin[:, 2] - 1e3 * (np.abs(skin[:, 0]) > 3)))
    corner_pts = {"l": skin[corner_l], "r": skin[corner_r]}
    landmarks = {
        "mouth_corner_l_index": np.array(corner_l),
        "mouth_corner_r_index": np.array(corner_r),
        "upper_lip_inner_index": np.array(centre_col),
        "lower_lip_inner_index": np.array(dup[int(centre_col)]),
        "upper_lip_outer_index": np.array(upper_outer),
        "lower_lip_outer_index": np.array(lower_outer),
        "nose_tip_index": np.array(nose_i),
        "chin_index": np.array(chin_i),
        "upper_lip_contour_index": slit.copy(),
        "lower_lip_contour_index": np.array([dup[int(v)] for v in slit]),
        # Which side of the mouth slit each skin vertex is on (by mesh row, so the curved
        # contour cannot mislead a height test): the lips' contact correction spreads onto these.
        "upper_lip_region_index": np.flatnonzero(above_slit),
        "lower_lip_region_index": np.flatnonzero(below_slit),
        "mouth_corner_l": corner_pts["l"],
        "mouth_corner_r": corner_pts["r"],
        "mouth_center": np.array([0.0, skin[centre_col, 1], z_lip - 6.0]),
        "eye_centre_l": eye_centres["l"],
        "eye_centre_r": eye_centres["r"],
        "condyle_l": np.array([a * 0.8, jaw["condyle_y"], jaw["condyle_z"]]),
        "condyle_r": np.array([-a * 0.8, jaw["condyle_y"], jaw["condyle_z"]]),
        "upper_incisor_edge": np.array([0.0, y_s - teeth["upper_show"], z_teeth]),
        "lower_incisor_edge": np.array([0.0, lo_top, z_teeth - teeth["thickness"] - 0.5]),
        "nose_tip": skin[nose_i],
        "chin": skin[chin_i],
    }
    for side, sgn in (("l", 1.0), ("r", -1.0)):
        cp = corner_pts[side]
        landmarks[f"zygoma_{side}"] = np.array([sgn * (hw + 20), y_m + 40, cp[2] - 14])
        landmarks[f"risorius_origin_{side}"] = np.array([sgn * (hw + 32), y_m - 2, cp[2] - 22])
    pivot = 0.5 * (landmarks["condyle_l"] + landmarks["condyle_r"])
    weights = {
        "skin": skin_w,
        "eyes": np.zeros(len(parts["eyes"].vertices)),
        "mouth": jaw_weight(cav_v, cav_v[:, 1] - (y_s - y_m)),
        "teeth_upper": np.zeros(len(up_v)),
        "teeth_lower": np.ones(len(lo_v)),
        "tongue": np.ones(len(to_v)),
    }
    info = {
        "jaw_pivot": pivot,
        "jaw_axis": np.array([1.0, 0.0, 0.0]),
        "jaw_weights": weights,
        "teeth_arches": arches,
    }
    return parts, landmarks, info
