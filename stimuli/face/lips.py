"""The mouth opening: a slit between the lips, the lips' inner lining, and the oral cavity.

* **Slit.**  The row of the grid at the stomion's height is cut between the mouth corners:
  its vertices stay on the upper lip and copies of them (same rest positions) start the lower
  lip, so the lips are separate surfaces that touch at rest and part when the jaw opens.
* **Lining.**  From the loop around the opening (right corner, upper contour, left corner,
  lower contour) rings of skin roll inward: the upper lip's inner surface goes back and up in
  front of the upper teeth to above their crowns, the lower lip's back and down in front of
  the lower teeth (the lips as their own swept surfaces joined to an inner mouth
  bag).  The lining is part of the skin mesh, so the lips have a rounded edge and thickness,
  the muscles move it with the lips, and the contact constraints keep it off the teeth.
* **Cavity** (part ``mouth``): a dark bag from the lining's last ring back to the pharynx,
  around both arches and the tongue; its upper half stays with the skull and its lower half
  rides the jaw.  Its front ring is glued to the lining each frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stimuli.face.head import smoothstep
from stimuli.face.params import Section


@dataclass
class Slit:
    """The cut mouth row: contour vertex indices and the corners."""

    upper: np.ndarray  # skin vertices of the upper inner contour, by x ascending
    lower: np.ndarray  # their copies, starting the lower lip
    corner_r: int
    corner_l: int


def cut_slit(
    points: np.ndarray, faces: np.ndarray, rows: int, cols: int, row: int, half_width: float
):
    """Duplicate the mouth row's vertices between the corners; returns (points, faces, Slit)."""
    ring = row * cols + np.arange(cols)
    inside = (np.abs(points[ring, 0]) < half_width) & (points[ring, 2] > 0)
    cols_in = np.flatnonzero(inside)
    if cols_in.size < 4:
        raise ValueError("the mouth row has fewer than 4 vertices between the corners")
    upper = ring[cols_in]
    dup = {int(v): len(points) + k for k, v in enumerate(upper)}
    points = np.vstack([points, points[upper]])
    faces = faces.copy()
    below = np.repeat(np.arange(rows - 1), 2 * cols) == row - 1  # faces just below the row
    sub = faces[below]
    for v, w in dup.items():
        sub[sub == v] = w
    faces[below] = sub
    lower = np.array([dup[int(v)] for v in upper])
    return (
        points,
        faces,
        Slit(upper, lower, int(ring[cols_in.min() - 1]), int(ring[cols_in.max() + 1])),
    )


def arch_front(x: np.ndarray, arch: dict) -> np.ndarray:
    """z of an arch's front face at x (the parabola of :class:`stimuli.face.contact.ToothArch`)."""
    k = arch["depth"] / arch["half_width"] ** 2
    return arch["z_front"] - k * np.clip(np.abs(x), 0, arch["half_width"]) ** 2


@dataclass
class Lining:
    """The lining rings appended to the skin."""

    loop: np.ndarray  # (L,) skin indices around the opening: corner_r, upper, corner_l, lower
    rings: np.ndarray  # (K, L) skin indices of the lining rings, outermost first
    upper_side: np.ndarray  # (L,) bool: the loop vertex belongs to the upper lip (corners: no)
    lower_side: np.ndarray


def slit_loop(slit: Slit) -> tuple[np.ndarray, np.ndarray]:
    """The loop around the opening (right corner, upper contour, left corner, lower contour
    back) and each vertex's side: +1 upper lip, -1 lower lip, 0 a corner."""
    loop = np.concatenate([[slit.corner_r], slit.upper, [slit.corner_l], slit.lower[::-1]])
    n_up = slit.upper.size
    side = np.zeros(loop.size)
    side[1 : 1 + n_up] = 1.0
    side[2 + n_up :] = -1.0
    return loop, side


def add_lining(
    points: np.ndarray,
    faces: np.ndarray,
    loop: np.ndarray,
    side: np.ndarray,
    y_stomion: float,
    arches: dict,
    sec: Section,
):
    """Append the lining rings to the skin from the opening's ``loop`` (with ``side``, see
    :func:`slit_loop`); returns (points, faces, Lining)."""
    n_up = int((side > 0).sum())
    p0 = points[loop]
    x = p0[:, 0]
    corners = loop[side == 0]
    hw = float(np.abs(points[corners, 0]).max())
    u = np.clip(np.abs(x) / hw, 0, 1)
    height = 1 - u ** sec.f("lining_corner_exponent", 1, 8)
    up_h, lo_h = sec.f("lining_height_up", 4, 25), sec.f("lining_height_down", 4, 25)
    gap = sec.f("lining_teeth_gap", 0.3, 5)
    roll, drop = sec.f("lining_roll_back", 0.5, 10), sec.f("lining_roll_down", 0, 10)
    corner_depth = sec.f("lining_corner_depth", 1, 15)
    narrow = sec.f("lining_narrowing", 0.7, 1.0)
    # (at the narrowed x the lining ends at: the arch is farther forward there)
    z_up = arch_front(x * narrow, arches["teeth_upper"]) + gap
    z_lo = arch_front(x * narrow, arches["teeth_lower"]) + gap
    z_back = np.where(side > 0, z_up, np.where(side < 0, z_lo, p0[:, 2] - corner_depth))
    # Near the corners the lining only goes a little way back.
    z_back = np.minimum(z_back * height + (p0[:, 2] - corner_depth) * (1 - height), p0[:, 2] - 1.0)
    y_back = y_stomion + side * height * np.where(side > 0, up_h, lo_h)
    p1 = p0 + np.stack(
        [np.zeros_like(x), np.where(side < 0, -drop, 0.0) * height, -roll * np.ones_like(x)], -1
    )
    p2 = np.stack([x * narrow, y_back, z_back], -1)
    k_rings = sec.i("lining_rings", 2, 20)
    ts = (np.arange(1, k_rings + 1) / k_rings)[:, None, None]
    new = (1 - ts) ** 2 * p0 + 2 * ts * (1 - ts) * p1 + ts * ts * p2  # quadratic Bezier
    base = len(points)
    points = np.vstack([points, new.reshape(-1, 3)])
    rings = base + np.arange(k_rings * loop.size).reshape(k_rings, loop.size)
    lf = []
    prev = loop
    for ring in rings:
        nxt_p, nxt_r = np.roll(prev, -1), np.roll(ring, -1)
        lf += [np.stack([prev, nxt_p, nxt_r], -1), np.stack([prev, nxt_r, ring], -1)]
        prev = ring
    lf = np.vstack(lf)
    # Orient the lining to face into the mouth: the upper lip's inner face looks down.
    pts = points
    up_faces = lf[np.isin(lf[:, 0], loop[side > 0])][: max(1, n_up)]
    nrm = np.cross(
        pts[up_faces[:, 1]] - pts[up_faces[:, 0]], pts[up_faces[:, 2]] - pts[up_faces[:, 0]]
    )
    if nrm[:, 1].sum() > 0:
        lf = lf[:, ::-1]
    return points, np.vstack([faces, lf]), Lining(loop, rings, side > 0, side < 0)


@dataclass
class Cavity:
    """The oral cavity bag (part ``mouth``) and how it follows the lining."""

    vertices: np.ndarray
    faces: np.ndarray
    colours: np.ndarray
    weights: np.ndarray  # jaw weight per vertex
    front: np.ndarray  # (L,) cavity vertices of the front ring (copies of the lining's last)
    follow: np.ndarray  # (N,) how much of the front ring's own move each vertex takes
    ring_of: np.ndarray  # (N,) which front-ring vertex each vertex follows


def build_cavity(
    points: np.ndarray,
    lining: Lining,
    skin_weights: np.ndarray,
    y_stomion: float,
    arches: dict,
    sec: Section,
    colours: dict,
    back_z: float,
) -> Cavity:
    """The cavity bag from the lining's last ring back to ``back_z`` minus the pharynx margin
    (``back_z``: the farthest back of the arches and the tongue)."""
    last = lining.rings[-1]
    f0 = points[last]
    n_l = last.size
    k_b = sec.i("cavity_rings", 3, 30)
    up, lo = arches["teeth_upper"], arches["teeth_lower"]
    z_end = min(back_z, up["z_front"] - up["depth"], lo["z_front"] - lo["depth"]) - sec.f(
        "pharynx_behind", 0, 40
    )
    # The crowns' buccal faces lie on the arch parabolas: the walls go just outside them.
    half_w = max(up["half_width"], lo["half_width"]) + sec.f("cheek_clearance", 1, 15)
    y_c = y_stomion + sec.f("cavity_centre_y", -20, 10)
    top, bottom = y_stomion + sec.f("palate_height", 8, 40), y_stomion - sec.f("floor_depth", 8, 50)
    psi = np.arctan2(f0[:, 1] - y_c, f0[:, 0])
    verts, t_all, w_all, ring_of = [f0], [np.zeros(n_l)], [skin_weights[last]], [np.arange(n_l)]
    lower_w = smoothstep(0.3, -0.3, np.sin(psi))
    clearance = sec.f("cheek_clearance", 1, 15)
    square = sec.f("cavity_squareness", 2, 20)

    def arch_x(arch, z):
        return arch["half_width"] * np.sqrt(np.clip((arch["z_front"] - z) / arch["depth"], 0, 1))

    for b in range(1, k_b + 1):
        t = b / k_b
        beta = smoothstep(0.0, 0.4, t)
        z = f0[:, 2] + (z_end - f0[:, 2]) * t**0.8
        # A rounded box in section (a superellipse), so the walls stay upright beside the
        # crowns over their whole height.
        sq = 2.0 / square
        sy = np.sign(np.sin(psi)) * np.abs(np.sin(psi)) ** sq
        sx = np.sign(np.cos(psi)) * np.abs(np.cos(psi)) ** sq
        y_out = y_c + np.where(sy > 0, top - y_c, y_c - bottom) * sy
        # The walls stay outside both arches' buccal faces at this depth.
        wall = np.maximum(np.maximum(arch_x(up, z), arch_x(lo, z)) + clearance, np.abs(f0[:, 0]))
        x_out = np.minimum(half_w, wall) * sx
        x_out = np.where(np.abs(x_out) < np.abs(f0[:, 0]), f0[:, 0], x_out)
        target = np.stack([x_out, y_out, z], -1)
        q = f0 + (target - f0) * beta
        q[:, 2] = z
        # (and after blending from the front ring too: never inside the arches)
        need = (np.maximum(arch_x(up, z), arch_x(lo, z)) + clearance) * np.abs(sx)
        q[:, 0] = np.sign(q[:, 0]) * np.maximum(np.abs(q[:, 0]), need)
        verts.append(q)
        t_all.append(np.full(n_l, t))
        w_all.append(skin_weights[last] + (lower_w - skin_weights[last]) * beta)
        ring_of.append(np.arange(n_l))
    v = np.vstack(verts)
    # Close the back with a fan.
    apex = np.array([[0.0, y_c, z_end - 2.0]])
    v = np.vstack([v, apex])
    t_all = np.concatenate([*t_all, [1.0]])
    w_all = np.concatenate([*w_all, [0.5]])
    ring_of = np.concatenate([*ring_of, [0]])
    faces = []
    for b in range(k_b):
        a, c = b * n_l + np.arange(n_l), (b + 1) * n_l + np.arange(n_l)
        faces += [
            np.stack([a, np.roll(a, -1), np.roll(c, -1)], -1),
            np.stack([a, np.roll(c, -1), c], -1),
        ]
    lastring = k_b * n_l + np.arange(n_l)
    faces.append(np.stack([lastring, np.roll(lastring, -1), np.full(n_l, len(v) - 1)], -1))
    faces = np.vstack(faces)
    # Seen from inside: the normals point into the cavity (toward its axis).
    ctr = np.array([0.0, y_c, 0.5 * (f0[:, 2].mean() + z_end)])
    fc = v[faces].mean(axis=1)
    nrm = np.cross(v[faces[:, 1]] - v[faces[:, 0]], v[faces[:, 2]] - v[faces[:, 0]])
    if np.sum(np.einsum("ij,ij->i", nrm, ctr - fc)) < 0:
        faces = faces[:, ::-1]
    follow = 1 - smoothstep(0.0, sec.f("follow_depth", 0.05, 1.0), t_all)
    gum = smoothstep(0.35, 0.05, t_all)  # the first rings are gum, then the dark cavity
    col = colours["mouth"] + (colours["gums"] - colours["mouth"]) * gum[:, None]
    return Cavity(v, faces, col, np.clip(w_all, 0, 1), np.arange(n_l), follow, ring_of)
