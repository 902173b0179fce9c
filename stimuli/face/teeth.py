"""Teeth: rounded crowns along parabolic arches, upper fixed, lower on the jaw.

Each arch is the parabola ``z = z_front - depth * (x / half_width)^2`` in plan.  Each crown is
a rounded box (a superellipsoid) bent along that parabola, so its labial face lies on it: the
swept box the contact constraint keeps the lips out of (:class:`stimuli.face.contact.ToothArch`)
holds every front tooth's labial surface.  The crowns thin toward the incisal edge.  Widths,
heights and thicknesses per tooth, from the midline back, are data (``[teeth.upper]``,
``[teeth.lower]``); the central incisors default to 8.5 mm wide and 10 mm long (typical adult central incisors).
"""

from __future__ import annotations

import numpy as np

from stimuli.face.params import Section


def _parabola_arclength(half_width: float, depth: float, n: int = 2001):
    """Table x -> arc length along the parabola from its apex (x >= 0)."""
    x = np.linspace(0.0, half_width, n)
    k = depth / half_width**2
    ds = np.sqrt(1.0 + (2 * k * x) ** 2)
    s = np.concatenate([[0.0], np.cumsum(0.5 * (ds[1:] + ds[:-1]) * np.diff(x))])
    return x, s, k


def _unit_superellipsoid(n_lat: int, n_lon: int, exponent: float):
    """Vertices in [-1, 1]^3 and outward faces of a rounded box (poles along +-v)."""
    lat = np.linspace(-np.pi / 2, np.pi / 2, n_lat + 2)[1:-1]
    lon = np.linspace(-np.pi, np.pi, n_lon, endpoint=False)
    P, L = np.meshgrid(lat, lon, indexing="ij")
    e = 2.0 / exponent

    def sp(c):
        return np.sign(c) * np.abs(c) ** e

    u = sp(np.cos(P)) * sp(np.cos(L))
    v = sp(np.sin(P))
    w = sp(np.cos(P)) * sp(np.sin(L))
    verts = np.stack([u, v, w], -1).reshape(-1, 3)
    verts = np.vstack([verts, [[0, -1, 0], [0, 1, 0]]])
    faces = []
    for j in range(n_lat - 1):
        a = j * n_lon + np.arange(n_lon)
        b = (j + 1) * n_lon + np.arange(n_lon)
        faces += [
            np.stack([a, np.roll(a, -1), np.roll(b, -1)], -1),
            np.stack([a, np.roll(b, -1), b], -1),
        ]
    bottom, top = n_lat * n_lon, n_lat * n_lon + 1
    r0, rn = np.arange(n_lon), (n_lat - 1) * n_lon + np.arange(n_lon)
    faces += [
        np.stack([np.full(n_lon, bottom), np.roll(r0, -1), r0], -1),
        np.stack([np.full(n_lon, top), rn, np.roll(rn, -1)], -1),
    ]
    faces = np.vstack(faces)
    # Make the winding outward (checked numerically: the normals point away from the centre).
    fc = verts[faces].mean(axis=1)
    n = np.cross(verts[faces[:, 1]] - verts[faces[:, 0]], verts[faces[:, 2]] - verts[faces[:, 0]])
    if np.sum(np.einsum("ij,ij->i", n, fc)) < 0:
        faces = faces[:, ::-1]
    return verts, faces


def _tooth_list(sec: Section) -> list[tuple[float, float, float, float]]:
    value = sec.data.get("crowns")
    sec._used.add(sec.key("crowns"))
    if (
        not isinstance(value, list)
        or not value
        or not all(isinstance(t, list) and len(t) == 4 for t in value)
    ):
        raise sec.table.error(
            sec.key("crowns"),
            "must list [width, height, thickness, edge_offset] (mm) per tooth, from the midline back",
        )
    for k, t in enumerate(value):
        if (
            not all(isinstance(v, int | float) and not isinstance(v, bool) for v in t)
            or min(t[:3]) <= 0
        ):
            raise sec.table.error(
                f"{sec.key('crowns')}[{k}]", "width, height and thickness must be > 0"
            )
    return [tuple(float(v) for v in t) for t in value]


def build_arch(sec: Section, y_edge: float, z_front: float, upper: bool, colour: np.ndarray):
    """One arch: (vertices, faces, colours, box) with ``box`` the swept box of its labial faces
    (``half_width``, ``depth``, ``thickness``, ``y_top``, ``y_bottom``, ``z_front``)."""
    hw, depth = sec.f("half_width", 10, 40), sec.f("depth", 10, 60)
    gap, exponent = sec.f("gap", 0.0, 1.5), sec.f("roundness", 2.0, 10.0)
    taper = sec.f("edge_thinning", 0.1, 1.0)
    crowns = _tooth_list(sec)
    xs, arc, k = _parabola_arclength(hw, depth)
    unit, ufaces = _unit_superellipsoid(8, 14, exponent)
    verts, faces, cols = [], [], []
    s_pos = 0.0
    y_min, y_max, thick_front = np.inf, -np.inf, crowns[0][2]
    sign_v = 1.0 if upper else -1.0  # crowns grow up from the upper edges, down from the lower
    for width, height, thick, edge_off in crowns:
        s_c = s_pos + width / 2
        s_pos += width
        if s_pos > arc[-1]:
            break
        for side in (1.0, -1.0):
            uu, vv, ww = unit.T
            s = s_c + uu * (width / 2 - gap / 2)  # along the arch
            x = np.interp(s, arc, xs)
            zc = z_front - k * x * x
            nx, nz = 2 * k * x, np.ones_like(x)
            nn = np.hypot(nx, nz)
            nx, nz = nx / nn, nz / nn
            t = (vv + 1) / 2  # 0 at the incisal edge, 1 at the gum
            local_thick = thick * (taper + (1 - taper) * np.clip(t / 0.6, 0, 1))
            inward = (ww + 1) / 2 * local_thick  # 0 on the labial face
            y = y_edge + sign_v * (edge_off + t * height)
            px = side * (x - inward * nx)
            pz = zc - inward * nz
            verts.append(np.stack([px, y, pz], -1))
            # (u, v, w) -> (along the arch * side, y * sign_v, -normal): keep faces outward.
            f = ufaces if side * -sign_v > 0 else ufaces[:, ::-1]
            faces.append(f + sum(len(v) for v in verts[:-1]))
            cols.append(colour * (0.94 + 0.06 * (1 - t))[:, None])  # a shade lighter at the edge
            y_min, y_max = min(y_min, y.min()), max(y_max, y.max())
    box = {
        "half_width": hw,
        "depth": depth,
        "thickness": thick_front,
        "y_top": float(y_max),
        "y_bottom": float(y_min),
        "z_front": float(z_front),
    }
    return np.vstack(verts), np.vstack(faces).astype(np.int64), np.vstack(cols), box
