"""Contact constraints on the posed skin: lips vs lips (with bilabial closure) and lips vs teeth.

The lips never pass through each other or through the teeth, and a
closure target really closes them.  Both are solved as constraints on the positions that the
muscle model and the jaw produce, in this order (see :meth:`FaceContact.apply`):

1. **Lips vs lips, and closure.**  For each pair k of facing inner-lip contour vertices the gap
   along +y is ``g_k = y(upper_k) - y(lower_k)`` (mm; < 0 means interpenetration; the gap of
   :class:`stimuli.muscles.LipContact` with up = +y, which also checks the pairs).  The pair
   is given the gap
   ``g'_k = (1 - c) * max(g_k, 0)``, ``c`` being the ``lip_closure`` channel in [0, 1]:
   penetration is always removed (the lips touch), ``c = 1`` closes every pair to touching
   and ``c = 0.5`` halves the gap.  Closure also takes away ``c`` of the pair's offset in x
   and z: the jaw swings the lower lip back as it opens (about 5.6 mm at 6 degrees), and lips
   that met only in height would leave a slot visible from the side; so with ``c = 1`` the
   two contour vertices meet at one point.  The change of the pair's offset is shared: the
   lower lip takes ``lower_share`` of it and the upper lip the rest, so with the default 0.7
   the lips meet 70 % of the way from the lower lip to the upper, mostly by the lower lip
   rising (and coming forward), as in real bilabial closure, where the lower lip does most of
   the work and the upper lip lowers a little.  Each contour vertex's move is also spread
   onto the lip around it by cosine fall-off weights over ``upper_spread_mm`` /
   ``lower_spread_mm`` of rest distance (:func:`stimuli.muscles.falloff_spread`), so the
   lips bend into contact rather than the contour row alone moving (no kink).  Where no pair
   interpenetrates and ``c = 0`` nothing moves.

1b. **Labiodental contact** (channel ``labiodental`` in [0, 1], for /f v/).  Each lower
   inner-contour vertex within the upper incisors' reach moves the fraction ``a`` of the way
   to its target on the upper arch: ``labiodental_lift_mm`` above the incisal edge and
   pressed ``labiodental_press_mm`` against the central incisors' labial face (the teeth
   constraint then settles it just in front; the arch's front within
   ``labiodental_flat_mm`` of the midline: laterally the lip does not follow the arch back),
   weighted by a cosine window that is 1 at the midline and 0 at ``labiodental_reach_mm``; the move is spread onto the lower lip by the same fall-off weights as
   closure.  The lower lip does it alone (the upper lip is raised, if at all, by muscles).
   The lower lip never rises above the upper lip's contour (the lip gap stays >= 0).

2. **Lips vs teeth.**  Each tooth arch is the swept box it is built from
   (:func:`stimuli.face.builtin._arch`): in plan (x, z) the parabola
   ``z = z_front - depth * (x / half_width)^2`` for ``|x| <= half_width`` and the strip
   ``thickness`` behind it along its normal; in height ``y_bottom <= y <= y_top``.  The lower
   arch rides the jaw rigidly, so skin vertices are taken into its rest frame by the inverse
   jaw rotation.  For each candidate vertex (skin within ``teeth_reach_mm`` of an arch at
   rest: the lips and the skin around the mouth) the closest point on the parabola gives the
   foot parameter ``x0`` and the signed distance ``d`` in front of the teeth.  A vertex whose ``d`` is below ``teeth_margin_mm +
   teeth_soft_mm`` is pushed out to

       d' = m + s * exp((d - m) / s - 1)        (m = teeth_margin_mm, s = teeth_soft_mm)

   which is C1 at ``d = m + s``, never below ``m`` and untouched in front of it; the push is
   weighted by smooth windows that are 1 over the arch's height and width and fall to 0 over
   ``teeth_taper_mm`` beyond them, so the lip drapes over an incisal edge instead of stepping.
   Lips always leave the teeth toward the front: they live in front of the dental arch.  The
   push is horizontal in world space (no y component), so it does not change the lip gaps of
   step 1 (which are along y) and the two constraints do not undo each other.  In the frame of
   a turned lower jaw a horizontal push has a vertical part, so a vertex in the taper band
   pushed part of the way can rise into the arch; a second, hard pass over the vertices that
   moved sends any still inside the box straight to ``d = m``.

Numbers come from the face's ``[contact]`` table; everything that does not depend on the pose
(pairs, spread weights, candidate vertices) is computed once at load.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from stimuli.muscles import Jaw, LipContact, falloff_spread
from stimuli.muscles.hinge import rotate_about_axis
from visemes.datafiles import DataTable
from visemes.errors import LipstimError

CLOSURE_CHANNEL = "lip_closure"
LABIODENTAL_CHANNEL = "labiodental"
UP = np.array([0.0, 1.0, 0.0])


def _smoothstep(e0: float, e1: float, x: np.ndarray) -> np.ndarray:
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _in_box(points: np.ndarray, idx: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The entries of ``idx`` whose points lie strictly inside the box (one axis at a time,
    most selective first: cheaper than a full (M, 3) comparison)."""
    for axis in (1, 2, 0):
        v = points[idx, axis]
        idx = idx[(v > lo[axis]) & (v < hi[axis])]
        if idx.size == 0:
            break
    return idx


@dataclass(frozen=True)
class ContactParams:
    """The ``[contact]`` table of a face TOML (mm, except ``lower_share``)."""

    lower_share: float
    upper_spread_mm: float
    lower_spread_mm: float
    teeth_margin_mm: float
    teeth_soft_mm: float
    teeth_taper_mm: float
    teeth_reach_mm: float
    labiodental_lift_mm: float = 0.8
    labiodental_reach_mm: float = 24.0
    labiodental_flat_mm: float = 4.0
    labiodental_press_mm: float = 0.5

    @classmethod
    def from_table(cls, table: DataTable) -> ContactParams:
        """Read and check ``[contact]``; errors cite the file and the key."""
        sec = table.section("contact")
        known = set(cls.__dataclass_fields__)
        for key in sec:
            if key not in known:
                raise table.error(f"contact.{key}", f"unknown key; valid: {', '.join(known)}")

        def num(key: str, lo: float, hi: float) -> float:
            return table.number(sec, key, "contact", lo=lo, hi=hi)

        params = cls(
            lower_share=num("lower_share", 0.0, 1.0),
            upper_spread_mm=num("upper_spread_mm", 0.0, 40.0),
            lower_spread_mm=num("lower_spread_mm", 0.0, 40.0),
            teeth_margin_mm=num("teeth_margin_mm", 0.0, 5.0),
            teeth_soft_mm=num("teeth_soft_mm", 0.0, 5.0),
            teeth_taper_mm=num("teeth_taper_mm", 0.0, 20.0),
            teeth_reach_mm=num("teeth_reach_mm", 0.0, 100.0),
            labiodental_lift_mm=num("labiodental_lift_mm", -3.0, 5.0),
            labiodental_reach_mm=num("labiodental_reach_mm", 1.0, 60.0),
            labiodental_flat_mm=num("labiodental_flat_mm", 0.0, 20.0),
            labiodental_press_mm=num("labiodental_press_mm", 0.0, 3.0),
        )
        for key in ("upper_spread_mm", "lower_spread_mm", "teeth_soft_mm", "teeth_taper_mm"):
            if getattr(params, key) <= 0.0:
                raise table.error(f"contact.{key}", "must be > 0")
        return params


@dataclass(frozen=True)
class ToothArch:
    """A tooth arch as the swept box it is built from (rest pose, mm; see module docstring)."""

    half_width: float
    depth: float
    thickness: float
    y_top: float
    y_bottom: float
    z_front: float

    def _k(self) -> float:
        return self.depth / self.half_width**2

    def front_z(self, x: np.ndarray) -> np.ndarray:
        """z of the front face (the parabola) at x."""
        return self.z_front - self._k() * x * x

    def foot(self, points: np.ndarray, iterations: int = 8) -> tuple[np.ndarray, np.ndarray]:
        """Closest point on the (extended) front parabola in plan, for (M, 3) points.

        Returns ``x0`` (M,), the foot's x, and ``d`` (M,), the signed distance from the foot
        along the front normal (> 0 in front of the teeth).  Newton's method from ``x0 = x``:
        exact for points in front of or within the arch (the distance is convex there, the
        front's radius of curvature being larger than the thickness for the built-in arch).
        """
        k = self._k()
        px, pz = points[:, 0], points[:, 2]
        x0 = px.copy()
        for _ in range(iterations):
            r = self.z_front - k * x0 * x0 - pz  # zc(x0) - pz
            slope = -2.0 * k * x0
            grad = (x0 - px) + r * slope
            hess = 1.0 + slope * slope - 2.0 * k * r
            x0 = x0 - grad / np.maximum(hess, 0.1)
        nx, nz = 2.0 * k * x0, np.ones_like(x0)
        norm = np.hypot(nx, nz)
        d = ((px - x0) * nx + (pz - self.front_z(x0)) * nz) / norm
        return x0, d

    def clearance_lower_bound(self, points: np.ndarray) -> np.ndarray:
        """(M,) a lower bound on ``d`` for points in front of the front face (any value for
        points behind it is negative): ``(z - front_z(x)) / sqrt(1 + front_z'(x)^2)``."""
        x = points[:, 0]
        slope = 2.0 * self._k() * x
        return (points[:, 2] - self.front_z(x)) / np.sqrt(1.0 + slope * slope)

    def normal(self, x0: np.ndarray) -> np.ndarray:
        """(M, 2) unit plan normal (x, z) of the front face at foot x0, pointing forward."""
        k = self._k()
        n = np.stack([2.0 * k * x0, np.ones_like(x0)], -1)
        return n / np.linalg.norm(n, axis=1, keepdims=True)

    def contains(self, points: np.ndarray) -> np.ndarray:
        """(M,) bool: the points lie inside the box (rest frame)."""
        x0, d = self.foot(points)
        y = points[:, 1]
        return (
            (np.abs(x0) <= self.half_width)
            & (d <= 0.0)
            & (d >= -self.thickness)
            & (y >= self.y_bottom)
            & (y <= self.y_top)
        )


class FaceContact:
    """Lip–lip contact with closure, then lip–teeth contact, on posed skin (module docstring).

    rest : (N, 3) rest skin. landmarks : the face's landmarks (contour and region indices).
    arches : part name -> ToothArch (rest pose). jaws : part name -> Jaw (rigid parts that ride
    the jaw; an arch without one is fixed to the skull). params : the ``[contact]`` table.
    """

    def __init__(
        self,
        rest: np.ndarray,
        landmarks: dict,
        arches: dict[str, ToothArch],
        jaws: dict[str, Jaw],
        params: ContactParams,
    ) -> None:
        self.params = params
        upper = np.asarray(landmarks["upper_lip_contour_index"], dtype=np.int64)
        lower = np.asarray(landmarks["lower_lip_contour_index"], dtype=np.int64)
        self.lips = LipContact(upper, lower, up=UP)
        self._upper, self._lower = upper, lower
        su, sl = 1.0 - params.lower_share, params.lower_share
        # One (N, M) matrix for both lips: the share of the change of pair k's offset that
        # node n takes, + for the upper lip (1 - lower_share, fading with rest distance) and
        # - for the lower (lower_share, fading); the contour vertices take their full share.
        # Only the rows that move are kept.
        n, m = len(rest), upper.size
        rings = landmarks.get("lining_rings_index")
        lining = np.zeros(0, np.int64) if rings is None else np.asarray(rings).ravel()
        region_u = np.setdiff1d(landmarks["upper_lip_region_index"], lining)
        region_l = np.setdiff1d(landmarks["lower_lip_region_index"], lining)
        wu = falloff_spread(rest, upper, region_u, params.upper_spread_mm).tolil()
        wl = falloff_spread(rest, lower, region_l, params.lower_spread_mm).tolil()
        if rings is not None:
            # The lips' inner lining follows its own column's contour vertex (by topology:
            # the nearest contour vertex in space can be another column's as the lining
            # rolls in), fading with rest distance from it.
            self._lining_spread(
                rest, np.asarray(rings), landmarks["mouth_loop_index"], upper, lower, wu, wl
            )
        contour = np.concatenate([upper, lower])
        wu[contour] = 0.0
        wl[contour] = 0.0
        eye = sp.csr_matrix((np.ones(m), (upper, np.arange(m))), shape=(n, m))
        eyl = sp.csr_matrix((np.ones(m), (lower, np.arange(m))), shape=(n, m))
        share = su * (wu.tocsr() + eye) - sl * (wl.tocsr() + eyl)
        share.eliminate_zeros()
        rows = np.unique(share.nonzero()[0])
        self._spread_rows = rows
        self._spread = share[rows].tocsr()  # (R, M)
        # The lower lip alone (labiodental contact): its contour and the lip around it.
        lower_only = (wl.tocsr() + eyl).tocsr()
        lower_only.eliminate_zeros()
        rows = np.unique(lower_only.nonzero()[0])
        self._lower_rows = rows
        self._lower_spread = lower_only[rows].tocsr()
        self._upper_arch = arches.get("teeth_upper")
        x = rest[lower, 0]
        u = np.clip(np.abs(x) / params.labiodental_reach_mm, 0.0, 1.0)
        self._ld_window = 0.5 * (1.0 + np.cos(np.pi * u))

        # Teeth: the candidate skin vertices (within reach of an arch at rest), and per
        # arch the box, in its own frame, outside which no push can be needed: beyond the
        # windows, or more than m + s in front of the apex (the parabola's z is <= z_front;
        # and where d < m + s, |x| <= |x0| + m + s).
        reach = params.teeth_reach_mm
        ms = params.teeth_margin_mm + params.teeth_soft_mm
        taper = params.teeth_taper_mm
        cands = []
        for name, arch in arches.items():
            jaw = jaws.get(name)
            if jaw is not None and not np.all(jaw.weights == 1.0):
                raise LipstimError(f"tooth arch {name} must ride the jaw rigidly (weights all 1)")
            side = arch.half_width + arch.thickness
            lo = np.array([-side, arch.y_bottom, arch.z_front - arch.depth - arch.thickness])
            hi = np.array([side, arch.y_top, arch.z_front])
            cands.append(
                np.flatnonzero(np.all((rest >= lo - reach) & (rest <= hi + reach), axis=1))
            )
        self._cand = np.unique(np.concatenate(cands)) if cands else np.zeros(0, np.int64)
        z_low = float(rest[self._cand, 2].min()) - reach if self._cand.size else 0.0
        self._arches = []
        for name, arch in arches.items():
            half = arch.half_width + taper + ms
            box = np.array(
                [
                    [-half, arch.y_bottom - taper, z_low],
                    [half, arch.y_top + taper, arch.z_front + ms],
                ]
            )
            corners = np.array(
                [[box[i, 0], box[j, 1], box[k, 2]] for i in (0, 1) for j in (0, 1) for k in (0, 1)]
            )
            self._arches.append((name, arch, jaws.get(name), box, corners))

    def _lining_spread(self, rest, rings, loop, upper, lower, wu, wl) -> None:
        p = self.params
        pos_u = {int(v): k for k, v in enumerate(upper)}
        pos_l = {int(v): k for k, v in enumerate(lower)}
        for c, v in enumerate(loop):
            v = int(v)
            if v in pos_u:
                w, k, radius = wu, pos_u[v], p.upper_spread_mm
            elif v in pos_l:
                w, k, radius = wl, pos_l[v], p.lower_spread_mm
            else:
                continue
            d = np.linalg.norm(rest[rings[:, c]] - rest[v], axis=1)
            w[rings[:, c], k] = np.cos(
                0.5 * np.pi * np.clip(d / radius, 0.0, 1.0)
            )  # as falloff_spread

    # --- the two constraints -----------------------------------------------------------------

    def close_lips(self, skin: np.ndarray, closure: float) -> np.ndarray:
        """Step 1, in place on ``skin`` (N, 3): lip-lip contact and closure. Returns skin."""
        offset = skin[self._upper] - skin[self._lower]  # (M, 3)
        g = offset[:, 1]  # = self.lips.gaps(skin) (up = +y), without re-validating the mesh
        delta = -closure * offset  # x and z: (1 - c) of the offset is left
        delta[:, 1] = (1.0 - closure) * np.maximum(g, 0.0) - g
        if np.any(delta):
            skin[self._spread_rows] += self._spread @ delta
            # Rounding can leave a touching pair at -1e-14 mm: make touching exact.
            neg = skin[self._upper, 1] < skin[self._lower, 1]
            if np.any(neg):
                skin[self._lower[neg], 1] = skin[self._upper[neg], 1]
        return skin

    def labiodental(self, skin: np.ndarray, amount: float) -> np.ndarray:
        """Step 1b, in place on ``skin``: the lower lip to the upper incisors. Returns skin."""
        arch = self._upper_arch
        if amount <= 0.0 or arch is None:
            return skin
        p = self.params
        lo = skin[self._lower]
        x = lo[:, 0]
        # Toward the central incisors' labial face (laterally the lip does not follow the
        # arch back; the teeth push keeps any part that meets the arch outside it).
        x0 = np.clip(x, -p.labiodental_flat_mm, p.labiodental_flat_mm)
        # The lip presses against the labial face (aims labiodental_press_mm behind it): the
        # teeth constraint then settles it just in front, in contact.
        z_target = arch.front_z(x0) - p.labiodental_press_mm
        target = np.stack([x, np.full_like(x, arch.y_bottom + p.labiodental_lift_mm), z_target], -1)
        # Never above the upper lip's contour.
        target[:, 1] = np.minimum(target[:, 1], skin[self._upper, 1])
        delta = amount * self._ld_window[:, None] * (target - lo)
        skin[self._lower_rows] += self._lower_spread @ delta
        neg = skin[self._upper, 1] < skin[self._lower, 1]
        if np.any(neg):
            skin[self._lower[neg], 1] = skin[self._upper[neg], 1]
        return skin

    def push_off_teeth(self, skin: np.ndarray, jaw_deg: float) -> np.ndarray:
        """Step 2, in place on ``skin`` (N, 3): move lip vertices out of the teeth. Returns skin."""
        if self._cand.size == 0:
            return skin
        # World boxes around each arch's (rotated) active box, then one pass over the
        # candidates with the box around both.
        boxes = []
        for _, _arch, jaw, box, corners in self._arches:
            theta = 0.0
            if jaw is not None and jaw_deg != 0.0:
                theta = np.radians(jaw_deg)
                c = rotate_about_axis(corners, jaw.pivot, jaw.axis, theta)
                boxes.append((theta, c.min(axis=0), c.max(axis=0)))
            else:
                boxes.append((theta, box[0], box[1]))
        lo_all = np.min([b[1] for b in boxes], axis=0)
        hi_all = np.max([b[2] for b in boxes], axis=0)
        first = _in_box(skin, self._cand, lo_all, hi_all)
        if first.size == 0:
            return skin
        for (_, arch, jaw, _, _), (theta, lo, hi) in zip(self._arches, boxes, strict=True):
            idx = _in_box(skin, first, lo, hi)
            if idx.size:
                moved = self._push(skin, idx, arch, jaw, theta, hard=False)
                if moved.size:
                    self._push(skin, moved, arch, jaw, theta, hard=True)
        return skin

    def _push(
        self,
        skin: np.ndarray,
        idx: np.ndarray,
        arch: ToothArch,
        jaw: Jaw | None,
        theta: float,
        hard: bool,
    ) -> np.ndarray:
        """Push skin[idx] out of one arch, in place; returns the indices that moved.

        Soft (the main pass): the eased, windowed push of the module docstring.  Hard (the
        check after it, on the vertices it moved): any that are still inside the box plus
        the margin go straight to ``d = m``.  They exist because a horizontal push has a
        vertical component in the frame of a turned lower jaw: a vertex in the taper band just
        below the arch, pushed only part of the way, can rise into it.
        """
        p = self.params
        m, s, taper = p.teeth_margin_mm, p.teeth_soft_mm, p.teeth_taper_mm
        pts = skin[idx]
        if theta != 0.0:
            pts = rotate_about_axis(pts, jaw.pivot, jaw.axis, -theta)
        # A point a height h above the front curve is at least h / sqrt(1 + slope^2) from it
        # (the concave curve lies below its tangent there): far ones skip the solve.
        reach = m if hard else m + s
        keep = arch.clearance_lower_bound(pts) < reach
        if not np.any(keep):
            return idx[:0]
        idx, pts = idx[keep], pts[keep]
        x0, d = arch.foot(pts)
        y = pts[:, 1]
        if hard:
            hit = (
                (d < m) & (np.abs(x0) <= arch.half_width) & (y >= arch.y_bottom) & (y <= arch.y_top)
            )
            if not np.any(hit):
                return idx[:0]
            need = m - d[hit]
        else:
            w = (1.0 - _smoothstep(arch.half_width, arch.half_width + taper, np.abs(x0))) * (
                _smoothstep(arch.y_bottom - taper, arch.y_bottom, y)
                * (1.0 - _smoothstep(arch.y_top, arch.y_top + taper, y))
            )
            hit = (d < m + s) & (w > 0.0)
            if not np.any(hit):
                return idx[:0]
            dh = d[hit]
            need = w[hit] * (m + s * np.exp((dh - m) / s - 1.0) - dh)  # along the normal, > 0
        n2 = arch.normal(x0[hit])
        normal = np.stack([n2[:, 0], np.zeros(len(n2)), n2[:, 1]], -1)
        if theta != 0.0:
            normal = rotate_about_axis(normal, np.zeros(3), jaw.axis, theta)
        # Push horizontally (world), by enough to cover `need` along the normal: moving s
        # along horiz / |horiz| gains s * |horiz| along the normal.  Only a jaw turned beyond
        # any speech angle (|horiz| < 0.5) falls back to the normal itself.
        horiz = normal.copy()
        horiz[:, 1] = 0.0
        hn = np.linalg.norm(horiz, axis=1)
        steep = hn < 0.5
        horiz[steep] = normal[steep]
        hn[steep] = 1.0
        skin[idx[hit]] += horiz * (need / (hn * hn))[:, None]
        return idx[hit]

    def apply(
        self, skin: np.ndarray, closure: float, jaw_deg: float, labiodental: float = 0.0
    ) -> np.ndarray:
        """New (N, 3) skin: :meth:`close_lips`, :meth:`labiodental`, then
        :meth:`push_off_teeth` (module docstring)."""
        out = np.array(skin, dtype=np.float64, copy=True)
        self.close_lips(out, closure)
        self.labiodental(out, labiodental)
        self.push_off_teeth(out, jaw_deg)
        return out
