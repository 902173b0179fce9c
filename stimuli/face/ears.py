"""Simple ears (part ``ears``): a head reads as a person only with ears, even simple ones.

Each ear is a closed flattened shell on an oval outline (narrower at the lobule), leaning back
and standing off the head toward its back edge.  Its lateral face has a raised helix rim, an
antihelix ridge and a hollow concha with a dark canal; its front edge is sunk into the side of
the head just behind the tragion, so no seam shows.  Ears do not move.
"""

from __future__ import annotations

import numpy as np

from stimuli.face.conformation import Plan
from stimuli.face.params import Reader


def tragion(plan: Plan, reader: Reader) -> tuple[float, float]:
    """(y, z) of the tragion: between nasion and subnasale heights, behind the nasion."""
    e = reader["ears"]
    y = plan.y_nasion + e.f("tragion_height", 0.2, 1.2) * (plan.y_subnasale - plan.y_nasion)
    z = plan.z_nasion - e.f("tragion_behind_nasion", 0.3, 0.7) * plan.head_length
    return y, z


def build_ears(plan: Plan, reader: Reader, skin: np.ndarray):
    """(vertices, faces, colours, {side: tragion point on the skin})."""
    e, col = reader["ears"], reader["colours"]
    y_t, z_t = tragion(plan, reader)
    length, width = e.f("length", 30, 90), e.f("width", 15, 50)
    lean, stand = np.radians(e.f("lean_deg", -10, 40)), np.radians(e.f("protrusion_deg", 0, 60))
    helix, anti, concha = e.f("helix", 0, 8), e.f("antihelix", 0, 6), e.f("concha_depth", 0, 12)
    thick = e.f("thickness", 1, 15)
    n_r, n_a = e.i("rings", 4, 40), e.i("segments", 12, 120)
    rho = np.linspace(0, 1, n_r + 1)[1:]
    psi = np.linspace(0, 2 * np.pi, n_a, endpoint=False)
    R, S = np.meshgrid(rho, psi, indexing="ij")
    # Outline: an oval, narrower below (the lobule).
    half_w = 0.5 * width * np.where(np.sin(S) < 0, 1 - 0.28 * np.sin(S) ** 2, 1.0)
    a = R * half_w * np.cos(S)  # + toward the back
    b = R * 0.5 * length * np.sin(S)  # + up
    # Relief of the lateral face.
    rim = helix * np.exp(-(((R - 0.9) / 0.09) ** 2)) * (np.sin(S) > -0.6)
    ridge = anti * np.exp(-(((R - 0.58) / 0.1) ** 2)) * np.clip(np.cos(S - 0.9), 0, None)
    cav = concha * np.exp(
        -(((a + 0.12 * width) / (0.2 * width)) ** 2 + ((b + 0.05 * length) / (0.17 * length)) ** 2)
    )
    front_c = rim + ridge - cav + thick * 0.5 * np.sqrt(np.clip(1 - R**2, 0, 1))
    back_c = -thick * 0.5 * np.sqrt(np.clip(1 - R**2, 0, 1))
    ear_c, canal_c = col.vec("ears", 3, 0, 1), col.vec("mouth", 3, 0, 1)
    darkness = np.clip(cav / max(concha, 1e-6), 0, 1)
    front_col = ear_c * (1 - 0.45 * darkness)[..., None]
    front_col = np.where((darkness > 0.85)[..., None], canal_c, front_col)
    verts, faces, cols, tragi = [], [], [], {}
    # Grid indices: centre, then rings x segments; front sheet then back sheet sharing the rim.
    n = n_r * n_a
    for sgn in (1.0, -1.0):
        near = (np.abs(skin[:, 1] - y_t) < 6) & (np.abs(skin[:, 2] - z_t) < 6)
        x_side = sgn * np.max(sgn * skin[near, 0]) if near.any() else sgn * plan.head_half_width
        tragi["l" if sgn > 0 else "r"] = np.array([x_side, y_t, z_t])
        up = np.array([0.0, np.cos(lean), -np.sin(lean)])
        back = np.array([0.0, -np.sin(lean), -np.cos(lean)])
        out = np.array([sgn, 0.0, 0.0])
        centre = np.array(
            [x_side - sgn * e.f("sunk", 0, 15), y_t + e.f("centre_above_tragion", -20, 30), z_t]
        ) - back * (0.5 * width - e.f("front_overlap", 0, 20))
        off = (a + 0.5 * width) * np.tan(stand)  # the back edge stands off the head
        fv = centre + a[..., None] * back + b[..., None] * up + (front_c + off)[..., None] * out
        bv = centre + a[..., None] * back + b[..., None] * up + (back_c + off)[..., None] * out
        # The outermost ring is shared: use the front sheet's rim for both.
        bv[-1] = fv[-1]
        base = sum(len(v) for v in verts)
        c_f = centre + (front_c[0].mean() + off[0].mean()) * out
        c_b = centre + (back_c[0].mean() + off[0].mean()) * out
        v = np.vstack([fv.reshape(-1, 3), bv[:-1].reshape(-1, 3), c_f, c_b])
        idx_f = np.arange(n).reshape(n_r, n_a)
        idx_b = np.vstack([n + np.arange(n - n_a).reshape(n_r - 1, n_a), idx_f[-1:]])
        apex_f, apex_b = len(v) - 2, len(v) - 1
        fl = []
        for grid, apex, flip in ((idx_f, apex_f, False), (idx_b, apex_b, True)):
            tri = [np.stack([np.full(n_a, apex), grid[0], np.roll(grid[0], -1)], -1)]
            for j in range(n_r - 1):
                a0, a1 = grid[j], grid[j + 1]
                tri += [
                    np.stack([a0, a1, np.roll(a1, -1)], -1),
                    np.stack([a0, np.roll(a1, -1), np.roll(a0, -1)], -1),
                ]
            tri = np.vstack(tri)
            # Orient: front sheet faces outward (+out), back sheet toward the head.
            nrm = np.cross(v[tri[:, 1]] - v[tri[:, 0]], v[tri[:, 2]] - v[tri[:, 0]])
            want = -1.0 if flip else 1.0
            if np.sum(nrm @ out) * want < 0:
                tri = tri[:, ::-1]
            fl.append(tri)
        faces.append(np.vstack(fl) + base)
        verts.append(v)
        cols.append(
            np.vstack(
                [
                    front_col.reshape(-1, 3),
                    np.broadcast_to(ear_c, (n - n_a, 3)),
                    ear_c * 0.55,
                    ear_c,
                ]
            )
        )
    return np.vstack(verts), np.vstack(faces), np.vstack(cols), tragi
