"""Facial features as displacement fields along the base surface's normals.

In the tradition of Parke (1982), features are shaped by a few numbers each: the nose (dorsum,
rounded tip, columella and alae with their grooves), the lips (vermilion with Cupid's bow,
white roll, philtrum), the labiomental and nasolabial folds, brow ridge, cheekbones and orbit
hollows.  Midline amplitudes are set so the profile passes through the plan's landmarks
(nasion, pronasale, subnasale, labrale superius and inferius: Farkas 1994 names); the numbers
shaping each feature are in the face TOML (``[nose]``, ``[lips]``, ``[relief]``).
"""

from __future__ import annotations

import numpy as np

from stimuli.face.conformation import Plan
from stimuli.face.head import smoothstep
from stimuli.face.params import Reader


def _gauss2(x: np.ndarray, y: np.ndarray, cx: float, cy: float, sx: float, sy: float):
    return np.exp(-0.5 * (((x - cx) / sx) ** 2 + ((y - cy) / sy) ** 2))


def _smax(a: np.ndarray, b: np.ndarray, k: float) -> np.ndarray:
    h = np.clip(0.5 + 0.5 * (a - b) / k, 0.0, 1.0)
    return b * (1 - h) + a * h + k * h * (1 - h)


def _segment_distance(x, y, a, b):
    """Distance in the plane from (x, y) to the segment a-b, and which side (sign of cross)."""
    ax, ay = a
    bx, by = b
    dx, dy = bx - ax, by - ay
    t = np.clip(((x - ax) * dx + (y - ay) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
    px, py = ax + t * dx, ay + t * dy
    side = np.sign((x - ax) * dy - (y - ay) * dx)
    return np.hypot(x - px, y - py), side, t


class Midline:
    """The base surface's profile at x = 0: depth z and normal z-component as functions of y."""

    def __init__(self, points: np.ndarray, normals: np.ndarray, mid: np.ndarray):
        front = mid[points[mid, 2] > 0]
        order = np.argsort(points[front, 1])
        self.y = points[front[order], 1]
        self.z = points[front[order], 2]
        n = normals[front[order]]
        self.nz = np.clip(n[:, 2] / np.maximum(np.hypot(n[:, 0], n[:, 2]), 1e-6), 0.3, 1.0)

    def depth(self, y) -> np.ndarray:
        return np.interp(y, self.y, self.z)

    def normal_z(self, y) -> np.ndarray:
        return np.interp(y, self.y, self.nz)


def lip_outline(plan: Plan, reader: Reader, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Heights above (upper) and below (lower) the stomion of the vermilion borders at x, mm.

    The upper border is Cupid's bow: peaks over the philtral columns and a dip at the midline.
    """
    lp = reader["lips"]
    u = np.clip(np.abs(x) / plan.mouth_half_width, 0.0, 1.0)
    peak = lp.f("bow_peak", 0.05, 0.6)
    bow = 1.0 + lp.f("bow_height", 0, 0.5) * np.exp(-(((u - peak) / 0.13) ** 2))
    bow -= lp.f("bow_dip", 0, 0.5) * np.exp(-((u / 0.07) ** 2))
    upper = plan.upper_vermilion * (1 - u * u) ** lp.f("upper_taper", 0.2, 2.0) * bow
    lower = plan.lower_vermilion * (1 - u * u) ** lp.f("lower_taper", 0.2, 2.0)
    return upper, lower


def displacement(
    plan: Plan, reader: Reader, points: np.ndarray, normals: np.ndarray, midline: Midline
) -> np.ndarray:
    """(N,) displacement along the normal of every base point, mm."""
    x, y, z = points[:, 0], points[:, 1], points[:, 2]
    front = smoothstep(-10.0, 30.0, z)
    d = _relief(plan, reader, x, y)
    d = d + _lips(plan, reader, x, y, midline)
    d = _smax(d, _nose(plan, reader, x, y, midline), reader["nose"].f("blend", 0.1, 10))
    return d * front


def _relief(plan: Plan, reader: Reader, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    r = reader["relief"]
    ex = plan.eye_x
    out = np.zeros_like(x)
    # Brow ridge over each eye and the glabella between them (conformation.brow_ridge).
    for s in (1.0, -1.0):
        out += plan.brow_ridge * _gauss2(
            x,
            y,
            s * ex * r.f("brow_x_per_eye", 0.3, 1.5),
            plan.y_brow - r.f("brow_ridge_below_brow", -10, 15),
            r.f("brow_ridge_width", 4, 40),
            r.f("brow_ridge_height", 2, 20),
        )
        # Orbit hollows: the eye sits in a socket (the eye module carves the lids into it).
        out -= r.f("orbit_depth", 0, 25) * _gauss2(
            x,
            y,
            s * ex,
            r.f("orbit_y", -15, 15),
            r.f("orbit_width", 5, 30),
            r.f("orbit_height", 5, 30),
        )
        # Cheekbones (conformation.cheekbone).
        out += plan.cheekbone * _gauss2(
            x,
            y,
            s * (ex + r.f("cheekbone_x_beyond_eye", -10, 40)),
            r.f("cheekbone_y", -60, 0),
            r.f("cheekbone_width", 5, 40),
            r.f("cheekbone_height", 5, 30),
        )
        # Nasolabial fold: a groove from beside the ala toward the mouth corner.
        a = (
            s * (plan.nose_half_width + r.f("nasolabial_start_x", -5, 10)),
            plan.y_subnasale + r.f("nasolabial_start_y", -5, 15),
        )
        b = (
            s * (plan.mouth_half_width + r.f("nasolabial_end_x", -5, 20)),
            plan.y_stomion - r.f("nasolabial_end_below_stomion", -10, 25),
        )
        dist, _, t = _segment_distance(x, y, a, b)
        out -= (
            r.f("nasolabial_depth", 0, 5)
            * np.exp(-((dist / r.f("nasolabial_width", 0.5, 8)) ** 2))
            * np.sin(np.pi * np.clip(t, 0, 1)) ** 0.5
        )
    out += (
        plan.brow_ridge
        * r.f("glabella_per_brow", 0, 2)
        * _gauss2(
            x, y, 0.0, plan.y_glabella, r.f("glabella_width", 3, 30), r.f("glabella_height", 3, 30)
        )
    )
    # Labiomental fold under the lower lip, then the mental prominence of the chin.
    lower_border = plan.y_stomion - plan.lower_vermilion
    out -= r.f("labiomental_depth", 0, 8) * _gauss2(
        x,
        y,
        0.0,
        lower_border - r.f("labiomental_below_lip", 0, 15),
        r.f("labiomental_width", 5, 40),
        r.f("labiomental_height", 1, 10),
    )
    out += (
        plan.chin
        * r.f("mental_per_chin", 0, 2)
        * _gauss2(
            x,
            y,
            0.0,
            plan.y_gnathion + r.f("mental_above_gnathion", 0, 30),
            r.f("mental_width", 5, 30),
            r.f("mental_height", 3, 20),
        )
    )
    # Philtrum: a shallow groove between two columns, from the lip up to the nose.
    phil = smoothstep(
        plan.y_stomion + plan.upper_vermilion * 0.9, plan.y_stomion + plan.upper_vermilion + 2, y
    ) * (1 - smoothstep(plan.y_subnasale - 4, plan.y_subnasale, y))
    col_x = r.f("philtrum_column_x", 2, 10)
    out += phil * (
        r.f("philtrum_column", 0, 3) * np.exp(-(((np.abs(x) - col_x) / 2.6) ** 2))
        - r.f("philtrum_groove", 0, 3) * np.exp(-((x / 2.6) ** 2))
    )
    return out


def _lips(plan: Plan, reader: Reader, x: np.ndarray, y: np.ndarray, midline: Midline) -> np.ndarray:
    lp = reader["lips"]
    hw = plan.mouth_half_width
    u = np.abs(x) / hw
    upper_h, lower_h = lip_outline(plan, reader, x)
    dy = y - plan.y_stomion
    # Midline amplitudes put the lips' most forward points at labrale superius / inferius.
    up_peak, lo_peak = lp.f("upper_peak", 0.2, 0.9), lp.f("lower_peak", 0.2, 0.9)
    y_ls = plan.y_stomion + up_peak * plan.upper_vermilion
    y_li = plan.y_stomion - lo_peak * plan.lower_vermilion
    amp_u = (plan.z_labrale_sup - midline.depth(y_ls)) / midline.normal_z(y_ls)
    amp_l = (plan.z_labrale_inf - midline.depth(y_li)) / midline.normal_z(y_li)
    edge_u, edge_l = lp.f("upper_edge", 0, 1), lp.f("lower_edge", 0, 1)
    fall_u, fall_l = lp.f("skin_fall", 0.1, 3), lp.f("lower_skin_fall", 0.1, 4)
    roll = lp.f("white_roll", 0, 2)

    def profile(t, peak, top, start, fall):
        """From ``start`` at the slit up to ``top`` at the peak, then down to 0 on the skin."""
        rise = start + (top - start) * np.sin(0.5 * np.pi * np.clip(t / peak, 0, 1))
        drop = top * np.cos(0.5 * np.pi * np.clip((t - peak) / (1 + fall - peak), 0, 1))
        return np.where(t < peak, rise, drop)

    t_u = np.clip(dy, 0, None) / (upper_h + 0.3)
    t_l = np.clip(-dy, 0, None) / (lower_h + 0.3)
    # Across the mouth: full in the middle, falling smoothly (zero slope at both ends) to
    # nothing a little beyond the corners.
    width_u = 1 - smoothstep(lp.f("upper_flat", 0.0, 0.95), lp.f("upper_reach", 1.0, 1.6), u)
    width_l = 1 - smoothstep(lp.f("lower_flat", 0.0, 0.95), lp.f("lower_reach", 1.0, 1.6), u)
    # Both lips start from the same depth at the slit (they meet there at rest).
    start = 0.5 * (amp_u * width_u * edge_u + amp_l * width_l * edge_l)
    up = profile(t_u, up_peak, amp_u * width_u, start, fall_u) + roll * width_u * np.exp(
        -(((t_u - 1) / 0.2) ** 2)
    )
    lo = profile(t_l, lo_peak, amp_l * width_l, start, fall_l) + roll * 0.6 * width_l * np.exp(
        -(((t_l - 1) / 0.2) ** 2)
    )
    d = np.where(dy >= 0, up, lo)
    # Corners (modiolus): the skin just beyond each commissure dips a little.
    corner = np.exp(-(((np.abs(x) - hw - 1.5) / 4.0) ** 2 + (dy / 4.5) ** 2))
    return d - lp.f("corner_dimple", 0, 3) * corner


def _nose(plan: Plan, reader: Reader, x: np.ndarray, y: np.ndarray, midline: Midline) -> np.ndarray:
    """The nose: a profile through nasion, pronasale and subnasale swept across a width."""
    n = reader["nose"]
    y_n, y_t, y_s = plan.y_nasion, plan.y_pronasale, plan.y_subnasale
    tip_round = n.f("tip_round", 0.02, 0.6)
    # Dorsum: straight from the nasion, rounding into the tip with zero slope.
    t = np.clip((y_n - y) / (y_n - y_t), 0, 1)
    sigma = 1 / (1 - tip_round / 2)
    u = np.clip(t - (1 - tip_round), 0, None)
    f_up = sigma * (np.minimum(t, 1 - tip_round) + u - u * u / (2 * tip_round))
    root = n.f("root_depth", 0, 10)
    z_up = plan.z_nasion + (plan.z_pronasale - plan.z_nasion) * f_up
    # Columella and tip underside: from the subnasale up to the tip.
    v = np.clip((y - y_s) / (y_t - y_s), 0, 1)
    z_lo = plan.z_subnasale + (plan.z_pronasale - plan.z_subnasale) * (
        1 - (1 - v) ** n.f("columella_exponent", 1.2, 5)
    )
    z_prof = np.where(y >= y_t, z_up, z_lo)
    amp = np.clip(z_prof - midline.depth(y), 0, None) / midline.normal_z(y)
    amp *= smoothstep(y_s - 1.0, y_s + n.f("subnasale_round", 0.2, 6), y) * (
        1 - smoothstep(y_n - root, y_n + 2, y)
    )
    # Width along the nose: root, dorsum, tip lobule.
    w_root, w_dorsum, w_tip = (
        n.f("root_half_width", 3, 20),
        n.f("dorsum_half_width", 3, 20),
        n.f("tip_half_width", 4, 25),
    )
    w = (
        w_root
        + (w_dorsum - w_root) * smoothstep(0.0, 0.35, t)
        + (w_tip - w_dorsum) * smoothstep(0.55, 1.0, t)
    )
    s = np.clip(np.abs(x) / w, 0, 1)
    body = amp * (1 - s * s) ** 2
    # Alae: a lobe each side of the tip, set off from the cheek by the alar groove.
    ax, ay = plan.nose_half_width - n.f("ala_inset", 2, 15), y_s + n.f("ala_above_subnasale", 0, 15)
    rx, ry = n.f("ala_half_width", 2, 15), n.f("ala_half_height", 2, 15)
    ala_h = n.f("ala_height", 0, 25)
    groove = n.f("alar_groove", 0, 4)
    out = body
    for sgn in (1.0, -1.0):
        rho = np.sqrt(((x - sgn * ax) / rx) ** 2 + ((y - ay) / ry) ** 2)
        lobe = ala_h * np.clip(1 - rho * rho, 0, None) ** 2
        # The alar crease runs around the lobe's upper and outer side (not under it).
        upper_side = smoothstep(-0.6, 0.3, (y - ay) / ry + 0.5 * np.abs(x - sgn * ax) / rx)
        crease = (
            groove
            * np.exp(-(((rho - 1.0) / n.f("alar_groove_width", 0.05, 1.0)) ** 2))
            * upper_side
        )
        out = _smax(out, lobe, 2.0) - crease
    return out
