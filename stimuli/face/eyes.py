"""Eyes: eyeballs (sclera, iris, pupil, cornea), the palpebral fissure and eyelids that close.

* **Fissure.**  Each eye opening is an almond between two arcs from the medial canthus (en)
  to the lateral canthus (ex) of the plan (Farkas 1994 widths).  Near the eye the skin is laid
  on a sphere about the eyeball centre whose radius is the eyeball's plus a lid thickness that
  depends on the signed distance to the almond: inside the opening the skin drops behind the
  eyeball, outside it rises to the lids' thickness, and farther out it blends into the face.
  The opening is therefore wherever the eyeball shows through, with no hole in the skin.
* **Eyelids** (part ``eyelids``): a thin shell just outside each eyeball, a lune between the
  upper lid's margin and a line hidden under the brow skin.  At rest its margin covers the top
  of the iris (1-2 mm, as in a relaxed gaze); the shell is the visible upper lid (tarsal plate) between
  the margin and the skin's fold.  Closing turns it about the horizontal axis through the
  eyeball centre (:class:`stimuli.muscles.Eyelid`, weight 1 at the margin falling to 0 at the
  hidden edge), so it slides over the eyeball without ever cutting it; the angle that brings
  the margin just under the lower lid is computed from the fissure's shape.
* **Eyeballs** (part ``eyes``): a sphere with rings at the pupil and iris edges (crisp
  colours) and a corneal bulge over the iris, so the key light leaves a highlight.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stimuli.face.conformation import Plan
from stimuli.face.head import smoothstep
from stimuli.face.params import Reader
from stimuli.muscles import Eyelid

SIDES = (("l", 1.0), ("r", -1.0))


@dataclass(frozen=True)
class Fissure:
    """The almond opening of one eye, in local coordinates: ``u`` lateral from the pupil axis
    (mm, + away from the nose), ``v`` up from the pupil centre (mm)."""

    u_medial: float
    u_lateral: float
    v_medial: float
    v_lateral: float
    upper: float  # height of the upper arc above the canthal line at its peak
    lower: float  # depth of the lower arc below it
    upper_peak: float  # where the peak lies, 0 (medial) .. 1 (lateral)
    lower_peak: float
    upper_fullness: float
    lower_fullness: float

    @staticmethod
    def _arc(t: np.ndarray, peak: float, fullness: float) -> np.ndarray:
        p = np.log(0.5) / np.log(peak)
        return np.sin(np.pi * np.clip(t, 0, 1) ** p) ** fullness

    def arcs(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Heights of the upper and lower borders at ``u`` (clamped to the opening's span)."""
        t = np.clip((u - self.u_medial) / (self.u_lateral - self.u_medial), 0, 1)
        base = self.v_medial + (self.v_lateral - self.v_medial) * t
        up = base + self.upper * self._arc(t, self.upper_peak, self.upper_fullness)
        return up, base - self.lower * self._arc(t, self.lower_peak, self.lower_fullness)

    def signed_distance(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Approximate signed distance (mm) to the opening's outline, < 0 inside."""
        up, lo = self.arcs(u)
        vert = np.maximum(v - up, lo - v)
        beyond = np.maximum(self.u_medial - u, u - self.u_lateral).clip(0, None)
        return np.where(beyond > 0, np.hypot(np.maximum(vert, 0), beyond), vert)


def fissure(plan: Plan, reader: Reader) -> Fissure:
    e = reader["eyes"]
    return Fissure(
        u_medial=plan.medial_canthus_x - plan.eye_x,
        u_lateral=plan.lateral_canthus_x - plan.eye_x,
        v_medial=e.f("medial_canthus_y", -6, 6),
        v_lateral=e.f("lateral_canthus_y", -6, 8),
        upper=e.f("upper_border_y", 2, 14)
        - e.f("medial_canthus_y", -6, 6) * 0.5
        - e.f("lateral_canthus_y", -6, 8) * 0.5,
        lower=-e.f("lower_border_y", -14, -2)
        + 0.5 * (e.f("medial_canthus_y", -6, 6) + e.f("lateral_canthus_y", -6, 8)),
        upper_peak=e.f("upper_peak", 0.2, 0.8),
        lower_peak=e.f("lower_peak", 0.2, 0.8),
        upper_fullness=e.f("upper_fullness", 0.3, 3.0),
        lower_fullness=e.f("lower_fullness", 0.3, 3.0),
    )


def carve_skin(skin: np.ndarray, plan: Plan, reader: Reader, fis: Fissure) -> np.ndarray:
    """New skin positions with each eye's lids laid over its eyeball (module docstring)."""
    e = reader["eyes"]
    radius = plan.eye_radius
    thick, ramp = e.f("lid_thickness", 0.5, 5), e.f("lid_ramp", 0.1, 3)
    blend_in, blend_out = e.f("blend_start", 0, 10), e.f("blend_end", 1, 20)
    floor = e.f("canthus_depth", 0, 12)
    out = skin.copy()
    for _, sgn in SIDES:
        c = plan.eye_centre(sgn)
        u = (skin[:, 0] - c[0]) * sgn
        v = skin[:, 1] - c[1]
        near = (np.abs(u) < 40) & (np.abs(v) < 30) & (skin[:, 2] > c[2] - 10)
        s = fis.signed_distance(u[near], v[near])
        g = np.where(s > 0, thick * (1 - np.exp(-s / ramp)), s * thick / ramp)
        r2 = u[near] ** 2 + v[near] ** 2
        # Off the eyeball (the canthi), the opening's floor stays canthus_depth in front of
        # the eyeball centre rather than dropping to its equator.
        z_lid = c[2] + np.maximum(np.sqrt(np.clip((radius + g) ** 2 - r2, 0, None)), floor)
        w = 1 - smoothstep(blend_in, blend_out, s)
        idx = np.flatnonzero(near)
        # Inside the opening the skin must be behind the eyeball, whatever the face was.
        z_face = np.where(s < 0, np.minimum(skin[idx, 2], z_lid), skin[idx, 2])
        out[idx, 2] = z_face + w * (z_lid - z_face)
    return out


@dataclass
class Eyes:
    """The eyeball and eyelid parts and what posing the lids needs."""

    ball_vertices: np.ndarray
    ball_faces: np.ndarray
    ball_colours: np.ndarray
    lid_vertices: np.ndarray
    lid_faces: np.ndarray
    lid_colours: np.ndarray
    lids: dict[str, Eyelid]  # side -> hinge over the eyelids part's vertices
    close_deg: dict[str, float]  # side -> angle that closes the lid
    raise_deg: float
    centres: dict[str, np.ndarray]
    margin_index: dict[str, np.ndarray]  # side -> eyelid vertices of the lid margin

    def lid_positions(self, close: dict[str, float], raise_: dict[str, float]) -> np.ndarray:
        out = self.lid_vertices
        for side, hinge in self.lids.items():
            angle = (
                close.get(side, 0.0) * self.close_deg[side] - raise_.get(side, 0.0) * self.raise_deg
            )
            if angle != 0.0:
                out = hinge.rotate(out, angle)
        return out


def _colour(reader: Reader, key: str) -> np.ndarray:
    return reader["colours"].vec(key, 3, 0.0, 1.0)


def build_eyes(plan: Plan, reader: Reader, fis: Fissure) -> Eyes:
    e = reader["eyes"]
    radius = plan.eye_radius
    iris_r, pupil_r = e.f("iris_radius", 3, 8), e.f("pupil_radius", 0.8, 4.5)
    cornea = e.f("cornea_bulge", 0, 2)
    n_lat, n_lon = e.i("ball_rings", 12, 80), e.i("ball_segments", 12, 128)
    # Polar angles from the front pole, with rings doubled at the pupil and iris edges.
    a_pupil, a_iris = np.arcsin(pupil_r / radius), np.arcsin(iris_r / radius)
    a = np.concatenate(
        [
            np.linspace(0, a_pupil, 5)[1:],
            [a_pupil + 0.002],
            np.linspace(a_pupil, a_iris, 8)[1:-1],
            [a_iris - 0.002, a_iris + 0.004],
            np.linspace(a_iris, np.pi, n_lat)[1:-1],
        ]
    )
    lon = np.linspace(0, 2 * np.pi, n_lon, endpoint=False)
    A, L = np.meshgrid(a, lon, indexing="ij")
    unit = np.stack([np.sin(A) * np.cos(L), np.sin(A) * np.sin(L), np.cos(A)], -1).reshape(-1, 3)
    unit = np.vstack([[0, 0, 1.0], unit, [0, 0, -1.0]])
    ang = np.arccos(np.clip(unit[:, 2], -1, 1))
    # Corneal bulge: the front cap rises smoothly over the iris.
    bulge = (
        cornea
        * np.clip(1 - (np.sin(ang) / (iris_r / radius * 1.15)) ** 2, 0, None) ** 2
        * (unit[:, 2] > 0)
    )
    local = unit * (radius + bulge)[:, None]
    faces = _sphere_faces(len(a), n_lon)
    col_s, col_i, col_p = (
        _colour(reader, "sclera"),
        _colour(reader, "iris"),
        _colour(reader, "pupil"),
    )
    col_l = _colour(reader, "limbus")
    rad = radius * np.sin(ang) * (ang < np.pi / 2) + 99 * (ang >= np.pi / 2)
    t_iris = np.clip((rad - pupil_r) / (iris_r - pupil_r), 0, 1)
    iris = col_i * (0.75 + 0.5 * np.sin(np.pi * t_iris) ** 2)[:, None]
    iris = iris + (col_l - iris) * smoothstep(0.75, 1.0, t_iris)[:, None]
    colours = np.where((rad <= iris_r)[:, None], iris, col_s)
    colours = np.where((rad <= pupil_r + 0.01)[:, None], col_p, colours)
    # The sclera darkens a little toward the back (never seen, but keeps the rim soft).
    colours = np.where(
        (rad > iris_r)[:, None],
        col_s * (0.8 + 0.2 * smoothstep(-0.2, 0.6, unit[:, 2]))[:, None],
        colours,
    )

    verts, fs, cols, centres = [], [], [], {}
    for side, sgn in SIDES:
        c = plan.eye_centre(sgn)
        centres[side] = c
        fs.append(faces + sum(len(v) for v in verts))
        verts.append(local + c)
        cols.append(colours)
    lid = _lids(plan, reader, fis, centres)
    return Eyes(np.vstack(verts), np.vstack(fs), np.vstack(cols), *lid[:6], centres, lid[6])


def _sphere_faces(n_rings: int, n_lon: int) -> np.ndarray:
    """Faces of a sphere: front pole 0, rings 1.., back pole last (outward, counter-clockwise)."""
    ring = lambda k: 1 + k * n_lon + np.arange(n_lon)  # noqa: E731
    out = [np.stack([np.zeros(n_lon, int), ring(0), np.roll(ring(0), -1)], -1)]
    for k in range(n_rings - 1):
        a, b = ring(k), ring(k + 1)
        out += [
            np.stack([a, b, np.roll(b, -1)], -1),
            np.stack([a, np.roll(b, -1), np.roll(a, -1)], -1),
        ]
    back = 1 + n_rings * n_lon
    last = ring(n_rings - 1)
    out.append(np.stack([np.full(n_lon, back), np.roll(last, -1), last], -1))
    return np.vstack(out)


def _lids(plan: Plan, reader: Reader, fis: Fissure, centres: dict[str, np.ndarray]):
    e = reader["eyes"]
    lid = reader["lids"]
    rs = plan.eye_radius + lid.f("gap", 0.1, 2)
    cover = lid.f("iris_cover", 0, 4)
    beta_m = np.arcsin((e.f("iris_radius", 3, 8) - cover) / rs)
    beta_top = beta_m + np.radians(lid.f("height_deg", 10, 80))
    n_g, n_b = lid.i("segments", 8, 120), lid.i("rows", 4, 40)
    gam = np.linspace(-np.pi / 2, np.pi / 2, n_g + 2)[1:-1]
    # Rows bunched at the margin, where the lash line is drawn.
    bet = beta_m + (beta_top - beta_m) * np.linspace(0, 1, n_b) ** 1.6
    G, B = np.meshgrid(gam, bet, indexing="ij")
    w = 1 - smoothstep(beta_m, beta_top, B)
    lash = lid.f("lash_width_deg", 0.1, 10)
    skin, lash_c = _colour(reader, "eyelid"), _colour(reader, "lashes")
    col = skin + (lash_c - skin) * (1 - smoothstep(0, np.radians(lash), B - beta_m))[..., None]
    faces = []
    for i in range(n_g - 1):
        for j in range(n_b - 1):
            a, b, c, d = i * n_b + j, (i + 1) * n_b + j, (i + 1) * n_b + j + 1, i * n_b + j + 1
            faces += [[a, b, c], [a, c, d]]
    faces = np.asarray(faces, dtype=np.int64)
    verts, fs, cols, weights, margins, close = [], [], [], {}, {}, {}
    overlap = lid.f("closed_overlap", 0, 4)
    cover_to = lid.f("closed_cover_fraction", 0.3, 1.0)
    n_all = 2 * n_g * n_b
    for k, (side, sgn) in enumerate(SIDES):
        c = centres[side]
        # gamma > 0 toward the lateral side of this eye.
        p = np.stack(
            [sgn * np.sin(G) * rs, np.cos(G) * np.sin(B) * rs, np.cos(G) * np.cos(B) * rs], -1
        )
        f = faces if sgn > 0 else faces[:, ::-1]
        fs.append(f + k * n_g * n_b)
        verts.append(p.reshape(-1, 3) + c)
        cols.append(col.reshape(-1, 3))
        wk = np.zeros(n_all)
        wk[k * n_g * n_b : (k + 1) * n_g * n_b] = w.ravel()
        weights[side] = wk
        margins[side] = k * n_g * n_b + np.arange(n_g) * n_b
        # Closing angle: the margin, turned down, lies under the lower border everywhere.
        # (Only over the eyeball: beyond its silhouette, at the canthi, the opening shows
        # the recessed skin of the caruncle, which a shell on the eyeball cannot cover.)
        u = np.sin(gam) * rs
        _, lower = fis.arcs(u)
        inside = (u > fis.u_medial) & (u < fis.u_lateral) & (np.abs(np.sin(gam)) <= cover_to)
        deltas = np.radians(np.arange(0, 120, 0.25))
        y = np.cos(gam)[None, :] * np.sin(beta_m - deltas[:, None]) * rs
        ok = np.all((y <= lower[None, :] - overlap) | ~inside[None, :], axis=1)
        close[side] = float(np.degrees(deltas[np.argmax(ok)])) if ok.any() else 90.0
    hinges = {side: Eyelid(centres[side], (1.0, 0.0, 0.0), weights[side]) for side, _ in SIDES}
    return (
        np.vstack(verts),
        np.vstack(fs),
        np.vstack(cols),
        hinges,
        close,
        lid.f("raise_deg", 0, 30),
        margins,
    )
