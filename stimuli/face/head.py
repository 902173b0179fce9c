"""The base head surface: a smooth union of primitives, sampled on a latitude/longitude grid.

The head, face, jaw and neck masses are simple solids (a superellipsoid cranium, ellipsoids for
the midface and the muzzle over the dental arches, capsules along the mandible and a neck)
joined by a polynomial smooth minimum of their signed distances, so the shape is organic and
each mass is set by one or two conformation measures ("a smooth parametric head
surface").  Features (nose, lips, eyes ...) are added on top by :mod:`stimuli.face.features`.

The surface is sampled along rays from a centre at the height of the stomion: row ``j`` is
the latitude ``phi_j`` of the ray (from the neck up to the crown), column ``i`` its longitude
``theta_i`` (0 = straight ahead, +z).  Latitude 0 is then exactly the height of the stomion
across the whole mouth, so the mouth slit is one straight row of the grid.  Rows and columns
are denser where the face needs detail (the lips, nose and eyes; Parke 1982 also spent his
polygons there); the densities are data (``[mesh]``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stimuli.face.conformation import Plan
from stimuli.face.params import Reader, Section


def smoothstep(e0: float, e1: float, x) -> np.ndarray:
    t = np.clip((np.asarray(x, dtype=np.float64) - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def smin(a: np.ndarray, b: np.ndarray, k: float) -> np.ndarray:
    """Polynomial smooth minimum (blend radius k mm): a smooth union of two solids."""
    h = np.clip(0.5 + 0.5 * (b - a) / k, 0.0, 1.0)
    return b * (1.0 - h) + a * h - k * h * (1.0 - h)


def sd_ellipsoid(p: np.ndarray, centre, radii) -> np.ndarray:
    """Approximate signed distance to an ellipsoid (exact on the surface, smooth elsewhere)."""
    r = np.asarray(radii, dtype=np.float64)
    q = (p - np.asarray(centre)) / r
    k0 = np.sqrt(np.einsum("ij,ij->i", q, q))
    q /= r
    k1 = np.sqrt(np.einsum("ij,ij->i", q, q))
    return k0 * (k0 - 1.0) / np.maximum(k1, 1e-9)


def sd_superellipsoid(p: np.ndarray, centre, radii, exponent: float) -> np.ndarray:
    """Approximate signed distance to ``sum |q_i / r_i|^e = 1`` (e = 2: an ellipsoid)."""
    q = np.abs((p - np.asarray(centre)) / np.asarray(radii))
    k = np.sum(q**exponent, axis=-1) ** (1.0 / exponent)
    return (k - 1.0) * float(np.min(radii))


def sd_capsule(p: np.ndarray, a, b, radius: float, squash=(1.0, 1.0, 1.0)) -> np.ndarray:
    """Signed distance to a capsule from a to b (per-axis squash gives elliptical sections)."""
    s = np.asarray(squash, dtype=np.float64)
    a, b = np.asarray(a) / s, np.asarray(b) / s
    q = p / s
    ba = b - a
    qa = q - a
    h = np.clip((qa @ ba) / (ba @ ba), 0.0, 1.0)
    qa -= h[:, None] * ba
    return np.sqrt(np.einsum("ij,ij->i", qa, qa)) * float(np.min(s)) - radius


def smax(a: np.ndarray, b: np.ndarray, k: float) -> np.ndarray:
    """Polynomial smooth maximum (radius k mm): a smooth intersection of two solids."""
    return -smin(-a, -b, k)


@dataclass(frozen=True)
class Front:
    """The front of the face as a solid: behind the height field
    ``z = Z(x, y) - x^2 / (2 R(y))`` and inside an envelope ellipsoid, smoothly joined.
    Z is the midline profile through the plan's landmarks at x = 0; its detail (the
    difference from a smoothed profile: folds, the chin's prominence) fades with a Gaussian
    across x, so a fold at the midline does not run across the whole face."""

    y: np.ndarray  # fine table of heights (ascending)
    z: np.ndarray  # midline depth at each
    z_smooth: np.ndarray  # the same profile smoothed: what the face is away from the midline
    detail_width: float  # the profile's detail (folds, chin) fades over this half width
    radius: np.ndarray  # lateral radius of curvature at each
    outline_y: float  # the face's outline seen from the front: an ellipse about this height
    outline_half_height: float
    outline_half_width: float  # at its middle ...
    outline_chin_half_width: float  # ... tapering to this at its bottom
    back_z: float  # the front mass ends behind this (hidden inside the head)
    blend: float

    def outline(self, p: np.ndarray) -> np.ndarray:
        """Approximate signed distance to the outline cylinder (x-y ellipse, any z) and the
        back plane."""
        dy = (p[:, 1] - self.outline_y) / self.outline_half_height
        taper = smoothstep(0.0, -1.0, dy)
        rx = (
            self.outline_half_width
            + (self.outline_chin_half_width - self.outline_half_width) * taper
        )
        q = np.sqrt((p[:, 0] / rx) ** 2 + dy * dy)
        side = (q - 1.0) * np.minimum(rx, self.outline_half_height)
        return smax(side, self.back_z - p[:, 2], self.blend)

    def distance(self, p: np.ndarray) -> np.ndarray:
        zs = np.interp(p[:, 1], self.y, self.z_smooth)
        fade = np.exp(-0.5 * (p[:, 0] / self.detail_width) ** 2)
        zmid = zs + (np.interp(p[:, 1], self.y, self.z) - zs) * fade
        rad = np.interp(p[:, 1], self.y, self.radius)
        height = (p[:, 2] - (zmid - p[:, 0] ** 2 / (2.0 * rad))) / np.sqrt(
            1.0 + (p[:, 0] / rad) ** 2
        )
        return smax(height, self.outline(p), self.blend)


@dataclass(frozen=True)
class HeadShape:
    """The solid the base surface bounds: ``distance(points)`` < 0 inside."""

    terms: tuple  # (kind, args) of each primitive
    blends: tuple  # smooth-union radius (mm) for each primitive after the first

    def distance(self, p: np.ndarray) -> np.ndarray:
        out = None
        for (kind, args), k in zip(self.terms, (0.0, *self.blends), strict=True):
            if kind == "front":
                d = args.distance(p)
            else:
                d = {
                    "ellipsoid": sd_ellipsoid,
                    "superellipsoid": sd_superellipsoid,
                    "capsule": sd_capsule,
                }[kind](p, *args)
            out = d if out is None else smin(out, d, k)
        return out


def head_shape(plan: Plan, h: Section) -> HeadShape:
    """The primitives of ``[head]`` placed from the plan (see docs/faces.md for each one)."""
    cr = h.sub("cranium")
    r_y = cr.f("half_height", 50, 140)
    cranium = (
        "superellipsoid",
        (
            (0.0, plan.y_vertex - r_y, plan.z_glabella - plan.head_length / 2),
            (plan.head_half_width, r_y, plan.head_length / 2),
            cr.f("exponent", 1.6, 4.0),
        ),
    )
    front = ("front", _front(plan, h.sub("front")))
    ja = h.sub("jaw")
    r_m = ja.f("radius", 5, 30)
    y_go = plan.y_gnathion + ja.f("gonion_above_gnathion", 5, 70)
    z_go = plan.z_pogonion - plan.jaw_length
    x_go = plan.mandible_half_width - r_m
    chin_pt = np.array(
        [
            ja.f("chin_half_width", 0, 30),
            plan.y_gnathion + r_m,
            plan.z_pogonion - r_m - ja.f("chin_back", 0, 30),
        ]
    )
    ramus_top = np.array(
        [
            x_go - ja.f("ramus_inset", -10, 30),
            ja.f("ramus_top_y", -60, 20),
            z_go + ja.f("ramus_forward", -20, 40),
        ]
    )
    terms = [cranium, front]
    for s in (1.0, -1.0):
        sx = np.array([s, 1.0, 1.0])
        terms.append(("capsule", (chin_pt * sx, np.array([x_go * s, y_go, z_go]), r_m)))
        terms.append(("capsule", (np.array([x_go * s, y_go, z_go]), ramus_top * sx, r_m)))
    ch = h.sub("chin")
    r_c = ch.f("radius", 5, 30)
    terms.append(
        (
            "ellipsoid",
            (
                (0.0, plan.y_gnathion + r_c, plan.z_pogonion - r_c + plan.chin),
                (r_c * ch.f("width_per_radius", 0.5, 3.0), r_c, r_c),
            ),
        )
    )
    ne = h.sub("neck")
    z_neck = ne.f("z", -80, 40)
    terms.append(
        (
            "capsule",
            (
                (0.0, ne.f("top_y", -120, 40), z_neck),
                (0.0, ne.f("bottom_y", -500, -150), z_neck),
                plan.neck_half_width,
                (1.0, 1.0, plan.neck_half_width / plan.neck_half_depth),
            ),
        )
    )
    b = h.sub("blend")
    blends = (
        b.f("front", 1, 60),
        *([b.f("jaw", 1, 60)] * 4),
        b.f("chin", 1, 60),
        b.f("neck", 1, 80),
    )
    return HeadShape(tuple(terms), blends)


def pchip(xk: np.ndarray, yk: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Monotone piecewise-cubic interpolation (Fritsch-Carlson) of (xk, yk) at x (clamped):
    C1, and no overshoot between knots."""
    xk, yk = np.asarray(xk, dtype=np.float64), np.asarray(yk, dtype=np.float64)
    h = np.diff(xk)
    delta = np.diff(yk) / h
    d = np.zeros_like(yk)
    same = delta[:-1] * delta[1:] > 0
    w1, w2 = 2 * h[1:] + h[:-1], h[1:] + 2 * h[:-1]
    with np.errstate(divide="ignore", invalid="ignore"):
        inner = (w1 + w2) / (w1 / delta[:-1] + w2 / delta[1:])
    d[1:-1] = np.where(same, inner, 0.0)
    d[0], d[-1] = delta[0], delta[-1]
    x = np.clip(x, xk[0], xk[-1])
    k = np.clip(np.searchsorted(xk, x) - 1, 0, len(h) - 1)
    t = (x - xk[k]) / h[k]
    t2, t3 = t * t, t * t * t
    return (
        (2 * t3 - 3 * t2 + 1) * yk[k]
        + (t3 - 2 * t2 + t) * h[k] * d[k]
        + (-2 * t3 + 3 * t2) * yk[k + 1]
        + (t3 - t2) * h[k] * d[k + 1]
    )


def _front(plan: Plan, fr: Section) -> Front:
    """The front height field: midline depths at the plan's landmarks (monotone cubic)."""
    lip_base = fr.f("lip_base_behind", 0, 10)
    knots = [
        (
            plan.y_gnathion - fr.f("below_gnathion", 0, 30),
            plan.z_pogonion - fr.f("under_chin_back", 0, 40),
        ),
        (plan.y_gnathion + fr.f("pogonion_above_gnathion", 2, 30), plan.z_pogonion + plan.chin),
        (
            plan.y_stomion - plan.lower_vermilion - fr.f("sublabiale_below_lip", 0, 15),
            plan.z_sublabiale,
        ),
        # The lips' profile (their detail fades across x, so it stays at the mouth); the lip
        # feature adds the vermilion's own roll on top.
        (plan.y_stomion - 0.5 * plan.lower_vermilion, plan.z_labrale_inf - lip_base),
        (plan.y_stomion, plan.z_stomion - lip_base),
        (plan.y_stomion + 0.5 * plan.upper_vermilion, plan.z_labrale_sup - lip_base),
        (plan.y_subnasale, plan.z_subnasale - fr.f("under_nose_behind", 0, 15)),
        (plan.y_nasion, plan.z_nasion),
        (plan.y_glabella, plan.z_glabella),
        (
            plan.y_glabella + fr.f("forehead_rise", 10, 80),
            plan.z_glabella - fr.f("forehead_slope", -10, 40),
        ),
    ]
    ky, kz = np.array(knots).T
    if np.any(np.diff(ky) <= 0):
        raise fr.table.error(
            fr.key("sublabiale_below_lip"),
            "the midline landmarks are out of order (check the conformation heights)",
        )
    y = np.arange(ky[0] - 60.0, ky[-1] + 60.0, 0.5)
    z = pchip(ky, kz, y)
    # Beyond the end knots, continue along the end slopes.
    z = np.where(y < ky[0], kz[0] + (y - ky[0]) * fr.f("under_chin_slope", 0, 3), z)
    ry = [plan.y_gnathion, plan.y_stomion, plan.y_subnasale, 0.0, plan.y_glabella + 30]
    rr = [
        fr.f("radius_chin", 10, 200),
        fr.f("radius_mouth", 10, 200),
        fr.f("radius_nose", 10, 200),
        fr.f("radius_eyes", 10, 300),
        fr.f("radius_forehead", 10, 300),
    ]
    env = fr.sub("envelope")
    radius = pchip(ry, rr, y)
    sigma = fr.f("profile_smoothing", 1, 40) / 0.5  # in table steps (0.5 mm)
    k = np.arange(-int(3 * sigma), int(3 * sigma) + 1)
    kern = np.exp(-0.5 * (k / sigma) ** 2)
    z_smooth = np.convolve(np.pad(z, len(k) // 2, mode="edge"), kern / kern.sum(), mode="valid")
    return Front(
        y,
        z,
        z_smooth,
        fr.f("detail_half_width", 5, 80),
        radius,
        env.f("y", -120, 60),
        env.f("half_height", 40, 200),
        plan.face_half_width * env.f("width_per_face", 0.5, 1.5),
        plan.mandible_half_width * env.f("chin_width_per_mandible", 0.1, 1.5),
        env.f("back_z", -150, 80),
        env.f("blend", 1, 40),
    )


def _spacing(n: int, lo: float, hi: float, focus: list[tuple[float, float, float]]) -> np.ndarray:
    """n values from lo to hi, denser near each (centre, width, gain) of ``focus``."""
    fine = np.linspace(lo, hi, 8001)
    density = np.ones_like(fine)
    for centre, width, gain in focus:
        density += gain * np.exp(-(((fine - centre) / width) ** 2))
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (density[1:] + density[:-1]))])
    cdf /= cdf[-1]
    return np.interp(np.linspace(0.0, 1.0, n), cdf, fine)


def _focus(sec: Section, key: str) -> list[tuple[float, float, float]]:
    value = sec.data.get(key)
    sec._used.add(sec.key(key))
    if not isinstance(value, list) or not all(isinstance(v, list) and len(v) == 3 for v in value):
        raise sec.table.error(sec.key(key), "must be a list of [centre_deg, width_deg, gain]")
    return [(np.radians(a), np.radians(b), float(c)) for a, b, c in value]


@dataclass
class Grid:
    """The sampled base surface: ``points`` (rows * cols, 3), row-major, and its layout."""

    points: np.ndarray
    rows: int
    cols: int
    mouth_row: int
    centre: np.ndarray
    phi: np.ndarray
    theta: np.ndarray


def sample_grid(shape: HeadShape, plan: Plan, reader: Reader) -> Grid:
    """Cast the grid's rays from the centre and find where each leaves the solid."""
    m = reader["mesh"]
    rows, cols = m.i("rows", 40, 400), m.i("columns", 40, 600)
    if cols % 2:
        raise reader.table.error("mesh.columns", "must be even (the grid is mirror-symmetric)")
    centre = np.array([0.0, plan.y_stomion, m.f("ray_centre_z", -80, 60)])
    lo, hi = (
        np.radians(m.f("lowest_latitude", -89, -40)),
        np.radians(m.f("highest_latitude", 60, 89.5)),
    )
    focus = _focus(m, "row_focus")
    # Split the rows at latitude 0 in proportion to the density, so one row lies exactly there.
    whole = _spacing(rows, lo, hi, focus)
    j_m = int(np.argmin(np.abs(whole)))
    phi = np.concatenate(
        [_spacing(j_m + 1, lo, 0.0, focus), _spacing(rows - j_m, 0.0, hi, focus)[1:]]
    )
    # Longitudes: symmetric (column cols/2 is the midline, column 0 the back of the head).
    half = _spacing(cols // 2 + 1, 0.0, np.pi, _focus(m, "column_focus"))
    theta = np.concatenate([-half[::-1][:-1], half[:-1]])  # -pi .. pi (exclusive), 0 included
    P, T = np.meshgrid(phi, theta, indexing="ij")
    d = np.stack([np.cos(P) * np.sin(T), np.sin(P), np.cos(P) * np.cos(T)], -1)
    t = _ray_exit(shape, centre, d, m.f("ray_length", 100, 800))
    return Grid((centre + d * t[..., None]).reshape(-1, 3), rows, cols, j_m, centre, phi, theta)


def _march(shape: HeadShape, centre: np.ndarray, d: np.ndarray, length: float, step: float):
    """Bracket the outermost crossing of each ray (unit directions d, (M, 3)) by marching
    inward from ``length``; returns (lo, hi) with the point at lo inside, at hi outside."""
    n = len(d)
    lo, hi = np.zeros(n), np.full(n, length)
    found = np.zeros(n, dtype=bool)
    prev = np.full(n, length)
    for t in np.arange(length, -step / 2, -step):
        todo = np.flatnonzero(~found)
        if todo.size == 0:
            break
        inside = shape.distance(centre + d[todo] * t) < 0.0
        hit = todo[inside]
        lo[hit], hi[hit] = t, prev[hit]
        found[hit] = True
        prev[todo] = t
    return lo, hi


def _bisect(shape, centre, d, lo, hi, iterations: int) -> np.ndarray:
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        inside = shape.distance(centre + d * mid[:, None]) < 0.0
        lo = np.where(inside, mid, lo)
        hi = np.where(inside, hi, mid)
    return 0.5 * (lo + hi)


def _ray_exit(shape: HeadShape, centre: np.ndarray, d: np.ndarray, length: float) -> np.ndarray:
    """(rows, cols) distance along each ray of the grid d (rows, cols, 3) to the last crossing
    of the surface.

    Every third ray of every third row is marched from outside inward (4 mm steps) and
    bisected; the others start from the interpolated distance, bracketed 8 mm either side.
    A bracket that does not straddle the surface (a feature finer than the coarse grid) falls
    back to marching that ray.
    """
    rows, cols = d.shape[:2]
    jr = np.unique(np.r_[np.arange(0, rows, 3), rows - 1])
    ic = np.arange(0, cols, 3)
    coarse = d[np.ix_(jr, ic)].reshape(-1, 3)
    lo, hi = _march(shape, centre, coarse, length, 4.0)
    tc = _bisect(shape, centre, coarse, lo, hi, 12).reshape(len(jr), len(ic))
    # Interpolate over rows, then around the (wrapping) columns.
    t_rows = np.stack([np.interp(np.arange(rows), jr, tc[:, k]) for k in range(len(ic))], 1)
    ic_wrap = np.r_[ic, cols]
    t_guess = np.stack(
        [np.interp(np.arange(cols), ic_wrap, np.r_[t_rows[j], t_rows[j, 0]]) for j in range(rows)]
    )
    flat = d.reshape(-1, 3)
    lo, hi = t_guess.ravel() - 8.0, t_guess.ravel() + 8.0
    bad = (shape.distance(centre + flat * lo[:, None]) >= 0.0) | (
        shape.distance(centre + flat * hi[:, None]) < 0.0
    )
    if np.any(bad):
        lo[bad], hi[bad] = _march(shape, centre, flat[bad], length, 2.0)
    return _bisect(shape, centre, flat, lo, hi, 14).reshape(rows, cols)


def grid_faces(rows: int, cols: int) -> np.ndarray:
    """Quads between rows j, j+1 and columns i, i+1 (wrapping), as two triangles each,
    counter-clockwise seen from outside (+z at the front, rows going up)."""
    j, i = np.meshgrid(np.arange(rows - 1), np.arange(cols), indexing="ij")
    a = j * cols + i
    b = j * cols + (i + 1) % cols
    c = (j + 1) * cols + (i + 1) % cols
    d = (j + 1) * cols + i
    # Split each quad along the diagonal that keeps the mesh mirror-symmetric about x = 0.
    left = (i < cols // 2)[..., None]
    t1 = np.where(left, np.stack([a, b, c], -1), np.stack([a, b, d], -1))
    t2 = np.where(left, np.stack([a, c, d], -1), np.stack([b, c, d], -1))
    return np.stack([t1, t2], axis=2).reshape(-1, 3)


def cap_faces(ring: np.ndarray, apex: int, top: bool) -> np.ndarray:
    """A fan closing one ring of the grid at an apex vertex."""
    nxt = np.roll(ring, -1)
    if top:
        return np.stack([np.full(len(ring), apex), ring, nxt], -1)
    return np.stack([np.full(len(ring), apex), nxt, ring], -1)
