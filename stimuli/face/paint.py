"""Skin colours (linear-light albedo per vertex): lips, brows, lid creases, cheeks, nostrils.

Distinct albedos make a render read as a face.  Everything is painted from the
plan's landmarks on the rest surface, so the paint moves with the skin when it deforms (the
brows rise with the frontalis).  Colours are the face TOML's ``[colours]``; the sizes and
strengths of each painted region are its ``[paint]`` table.
"""

from __future__ import annotations

import numpy as np

from stimuli.face.conformation import Plan
from stimuli.face.eyes import SIDES, Fissure
from stimuli.face.features import lip_outline
from stimuli.face.head import smoothstep
from stimuli.face.params import Reader


def _mix(base: np.ndarray, colour: np.ndarray, amount: np.ndarray) -> np.ndarray:
    a = np.clip(amount, 0.0, 1.0)[:, None]
    return base * (1 - a) + colour * a


def lipness(plan: Plan, reader: Reader, base: np.ndarray, soft: float) -> np.ndarray:
    """(N,) 0..1: how much each vertex (rest position on the base surface) is red lip."""
    x, y = base[:, 0], base[:, 1]
    up, lo = lip_outline(plan, reader, x)
    dy = y - plan.y_stomion
    inside_x = 1 - smoothstep(plan.mouth_half_width - 0.5, plan.mouth_half_width + 0.8, np.abs(x))
    upper = 1 - smoothstep(up - soft, up + soft, dy)
    lower = 1 - smoothstep(lo - soft, lo + soft, -dy)
    return np.where(dy >= 0, upper, lower) * inside_x * (base[:, 2] > 0)


def paint_skin(
    plan: Plan,
    reader: Reader,
    skin: np.ndarray,
    base: np.ndarray,
    normals: np.ndarray,
    fis: Fissure,
) -> tuple[np.ndarray, np.ndarray]:
    """``(N, 3)`` albedo for the skin vertices (``base``: positions before the eye carving),
    and ``(N,)`` lip weights in [0, 1] (the red lip, softened at its edge)."""
    c, p = reader["colours"], reader["paint"]
    out = np.broadcast_to(c.vec("skin", 3, 0, 1), skin.shape).copy()
    x, y, z = skin[:, 0], skin[:, 1], skin[:, 2]
    front = z > 0
    # Warmth: cheeks, nose tip, chin; a shadow of beard where the face has one.
    for sgn in (1.0, -1.0):
        d = np.hypot(
            (x - sgn * (plan.eye_x + p.f("cheek_x_beyond_eye", -10, 30)))
            / p.f("cheek_width", 5, 40),
            (y - p.f("cheek_y", -60, 0)) / p.f("cheek_height", 5, 40),
        )
        out = _mix(
            out, c.vec("cheeks", 3, 0, 1), p.f("cheek_amount", 0, 1) * np.exp(-d * d) * front
        )
    tip = np.hypot(x / 9.0, (y - plan.y_pronasale) / 8.0)
    out = _mix(
        out, c.vec("cheeks", 3, 0, 1), p.f("nose_tip_amount", 0, 1) * np.exp(-tip * tip) * front
    )
    beard, beard_c = p.f("beard", 0, 1), c.vec("beard", 3, 0, 1)
    if beard > 0:
        jaw = smoothstep(plan.y_subnasale + 2, plan.y_subnasale - 4, y) * smoothstep(
            plan.y_gnathion - 25, plan.y_gnathion - 5, y
        )
        jaw *= smoothstep(
            plan.z_pogonion - plan.jaw_length - 10, plan.z_pogonion - plan.jaw_length + 20, z
        )
        out = _mix(out, beard_c, beard * jaw)
    # Nostrils: the underside of the nose beside the columella.
    down = -normals[:, 1]
    for sgn in (1.0, -1.0):
        d = np.hypot(
            (x - sgn * plan.nose_half_width * p.f("nostril_x", 0.1, 0.9))
            / p.f("nostril_width", 1, 10),
            (y - plan.y_subnasale - p.f("nostril_above_subnasale", 0, 8))
            / p.f("nostril_height", 0.5, 8),
        )
        out = _mix(
            out, c.vec("nostrils", 3, 0, 1), np.exp(-(d**4)) * smoothstep(0.2, 0.6, down) * front
        )
    # Around the eyes: a darker lid crease above, the lower lash line, the pink caruncle.
    for _, sgn in SIDES:
        u = (x - sgn * plan.eye_x) * sgn
        v = y
        s = fis.signed_distance(u, v)
        up, _ = fis.arcs(u)
        above = v > up - 0.5
        # The orbit's shadow: real eyes sit in a darker socket (the key light rarely reaches it).
        socket = np.exp(-((np.clip(s, 0, None) / p.f("socket_width", 1, 20)) ** 2)) * (s > -1.0)
        out = out * (1 - p.f("socket_shadow", 0, 0.9) * socket * front)[:, None]
        crease = (
            np.exp(-(((s - p.f("crease_above_border", 0, 8)) / p.f("crease_width", 0.3, 6)) ** 2))
            * above
        )
        out = _mix(out, c.vec("lid_crease", 3, 0, 1), p.f("crease_amount", 0, 1) * crease * front)
        lash = np.exp(-((s / p.f("lower_lash_width", 0.1, 3)) ** 2)) * ~above * (s > -0.5)
        out = _mix(out, c.vec("lashes", 3, 0, 1), p.f("lower_lash_amount", 0, 1) * lash * front)
        car = (s < 0.3) * smoothstep(fis.u_medial + 5.0, fis.u_medial + 1.0, u)
        out = _mix(out, c.vec("caruncle", 3, 0, 1), car * front)
        # Brows: a band along an arch over the eye, thick medially, thin at the tail.
        b0, b1 = (
            fis.u_medial - p.f("brow_start_medial", -5, 15),
            fis.u_lateral + p.f("brow_end_lateral", -5, 20),
        )
        t = (u - b0) / (b1 - b0)
        inside = smoothstep(-0.05, 0.04, t) * (1 - smoothstep(0.96, 1.04, t))
        centre = (
            plan.y_brow
            + p.f("brow_arch", 0, 10) * np.sin(np.pi * np.clip(t, 0, 1) ** 0.75)
            - p.f("brow_tail_drop", 0, 10) * np.clip(t, 0, 1) ** 3
        )
        half = p.f("brow_thickness", 1, 12) * (1 - 0.6 * np.clip(t, 0, 1)) / 2
        band = 1 - smoothstep(half * 0.55, half * 1.25, np.abs(y - centre))
        out = _mix(out, c.vec("brows", 3, 0, 1), p.f("brow_density", 0, 1) * band * inside * front)
    # Hair: a cap over the cranium, its line high on the forehead, above the ears at the sides
    # and low at the nape (painted, not modelled: no volume).
    hair = p.f("hair", 0, 1)
    hairline = np.where(
        z > 0,
        plan.y_brow
        + p.f("hairline_above_brow", 10, 90)
        - p.f("hairline_temple_drop", 0, 60) * (np.abs(x) / plan.head_half_width) ** 2,
        plan.y_brow
        + p.f("hairline_above_brow", 10, 90)
        - p.f("hairline_temple_drop", 0, 60)
        - p.f("hairline_nape_drop", 0, 150) * np.clip(-z / (0.5 * plan.head_length), 0, 1),
    )
    cap = smoothstep(hairline - 3.0, hairline + 5.0, y)
    out = _mix(out, c.vec("hair", 3, 0, 1), hair * cap)
    lips = lipness(plan, reader, base, p.f("lip_edge_softness", 0.05, 2))
    return _mix(out, c.vec("lips", 3, 0, 1), lips), np.clip(lips, 0.0, 1.0)
