"""The tongue: a small deformation model of a tube swept along a midsagittal spine.

The spine is a Catmull-Rom curve through five control points (root, back of the dorsum,
dorsum, blade, tip) in the jaw's rest frame; the surface is an elliptical section, flatter
underneath, whose half width and half height vary along it and vanish at the rounded tip.
The tongue rides the jaw rigidly; four channels (all 0..1) move the control points first:

* ``tongue_tip_raise``: the tip toward the alveolar ridge behind the upper incisors (/t d n l/);
* ``tongue_tip_protrude``: the tip forward between the incisors, just past the upper
  incisors' labial face, and thinner (/θ ð/);
* ``tongue_body_height``: the dorsum up toward the palate (/k g ŋ/, close front vowels);
* ``tongue_body_back``: the body back toward the pharynx (/k g ŋ/, back vowels).

The tip targets are points fixed to the upper teeth, so each frame they are taken into the
jaw's frame at that frame's angle: a raised tip reaches the ridge at any opening.  Then the
spine is threaded between the incisors: where it passes over the lower incisors it is lifted
clear of their edge, where it passes under the upper incisors it is kept below theirs, and
if the gap is too small for the tongue's thickness the section is thinned there.  All
distances are data (``[tongue]``), placed from the incisor landmarks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stimuli.face.params import Section
from stimuli.muscles.hinge import rotate_about_axis

CHANNELS = ("tongue_tip_raise", "tongue_tip_protrude", "tongue_body_height", "tongue_body_back")


def _catmull_rom_basis(n_ctrl: int, s: np.ndarray) -> np.ndarray:
    """(len(s), n_ctrl) weights of a uniform Catmull-Rom curve through the control points
    (end points doubled), at curve parameters s in [0, 1]."""
    seg = np.clip(s * (n_ctrl - 1), 0, n_ctrl - 1 - 1e-9)
    k = np.floor(seg).astype(int)
    t = seg - k
    t2, t3 = t * t, t * t * t
    w = np.stack(
        [
            -0.5 * t3 + t2 - 0.5 * t,
            1.5 * t3 - 2.5 * t2 + 1,
            -1.5 * t3 + 2 * t2 + 0.5 * t,
            0.5 * t3 - 0.5 * t2,
        ],
        -1,
    )
    basis = np.zeros((len(s), n_ctrl))
    for j, off in enumerate((-1, 0, 1, 2)):
        idx = np.clip(k + off, 0, n_ctrl - 1)
        np.add.at(basis, (np.arange(len(s)), idx), w[:, j])
    return basis


def _smooth(x: np.ndarray, half: int) -> np.ndarray:
    """Running mean over 2 * half + 1 samples (ends held)."""
    k = np.ones(2 * half + 1) / (2 * half + 1)
    return np.convolve(np.pad(x, half, mode="edge"), k, mode="valid")


def _bend_radius(spine: np.ndarray) -> np.ndarray:
    """(S,) radius of curvature of the spine at each sample (mm; large where straight)."""
    d1 = np.gradient(spine, axis=0)
    d2 = np.gradient(d1, axis=0)
    speed = np.linalg.norm(d1, axis=1)
    curv = np.linalg.norm(np.cross(d1, d2), axis=1) / np.maximum(speed, 1e-9) ** 3
    return 1.0 / np.maximum(curv, 1e-6)


@dataclass
class Tongue:
    """Rest mesh, control points and the numbers that pose it (see module docstring)."""

    ctrl: np.ndarray  # (5, 3) control points, jaw rest frame
    basis: np.ndarray  # (S, 5)
    half_width: np.ndarray  # (S,)
    half_height: np.ndarray  # (S,)
    cos_phi: np.ndarray  # (P,)
    sin_phi: np.ndarray  # (P,) (negative half already flattened)
    faces: np.ndarray
    vertices: np.ndarray  # rest
    tip_index: int
    alveolar: np.ndarray  # world point behind the upper incisors (tip raise target)
    interdental_z: float  # world z the protruded tip reaches
    upper_edge: np.ndarray  # world upper incisor edge (midline)
    upper_lingual_z: float
    lower_edge: np.ndarray  # lower incisor edge, jaw rest frame
    lower_lingual_z: float
    clearance: float
    body_raise: float
    body_back: float
    protrude_thin: float
    protrude_widen: float
    tip_weights: np.ndarray  # (5,) how much of the tip's move each control point takes
    inner_z: np.ndarray = None  # table: the lower crowns' lingual half width by depth
    inner_x: np.ndarray = None
    inner_top: np.ndarray = None

    def fit_width(self, spine: np.ndarray, half_height: np.ndarray) -> np.ndarray:
        """The half widths, narrowed to stay inside the lower arch at each sample's depth
        where the section reaches down between the crowns (not where it passes above them)."""
        inner = np.interp(spine[:, 2], self.inner_z, self.inner_x)
        between = spine[:, 1] - 0.6 * half_height < np.interp(
            spine[:, 2], self.inner_z, self.inner_top
        )
        return np.where(between, np.minimum(self.half_width, inner), np.inf)

    def surface(self, spine: np.ndarray, half_height: np.ndarray, half_width=None) -> np.ndarray:
        tan = np.gradient(spine, axis=0)
        tan /= np.linalg.norm(tan, axis=1, keepdims=True)
        up = np.stack([np.zeros(len(tan)), tan[:, 2], -tan[:, 1]], -1)  # tangent turned +90 deg
        up *= np.where(up[:, 1:2] < 0, -1.0, 1.0)  # point upward
        x = np.array([1.0, 0.0, 0.0])
        ring = (
            spine[:, None, :]
            + (
                (self.half_width if half_width is None else half_width)[:, None]
                * self.cos_phi[None, :]
            )[..., None]
            * x
            + (half_height[:, None] * self.sin_phi[None, :])[..., None] * up[:, None, :]
        )
        verts = ring[:-1].reshape(-1, 3)  # the last sample is the tip apex
        root = spine[0] - 1.0 * tan[0]
        return np.vstack([verts, spine[-1], root])

    def pose(self, values: dict, jaw) -> np.ndarray:
        """World vertices for tongue channels ``values`` and ``jaw`` (Jaw or None, angle in
        ``values['jaw_deg']``): deformed in the jaw's frame, then turned with it."""
        raise_, prot, height, back = (
            min(max(float(values.get(c, 0.0)), 0.0), 1.0) for c in CHANNELS
        )
        jaw_deg = float(values.get("jaw_deg", 0.0))
        if not (raise_ or prot or height or back):
            return (
                self.vertices
                if jaw is None or jaw_deg == 0.0
                else jaw.rotate(self.vertices, jaw_deg)
            )
        theta = np.radians(jaw_deg) if jaw is not None else 0.0

        def to_jaw(p):
            if theta == 0.0:
                return np.asarray(p, dtype=np.float64)
            return rotate_about_axis(np.atleast_2d(p), jaw.pivot, jaw.axis, -theta)[0]

        ctrl = self.ctrl.copy()
        total = raise_ + prot
        if total > 0:
            # Targets in the jaw's frame: the ridge, and the middle of the incisal gap just
            # past the upper incisors' labial face.
            upper_edge = to_jaw(self.upper_edge)
            interdental = to_jaw(np.array([0.0, self.upper_edge[1], self.interdental_z]))
            interdental[1] = 0.5 * (upper_edge[1] + self.lower_edge[1])
            target = (raise_ * to_jaw(self.alveolar) + prot * interdental) / total
            ctrl += self.tip_weights[:, None] * (min(total, 1.0) * (target - ctrl[-1]))
        ctrl[1:4, 1] += height * self.body_raise * np.array([0.6, 1.0, 0.5])
        ctrl[:4, 2] -= back * self.body_back * np.array([1.0, 1.0, 0.8, 0.4])
        ctrl[:4, 1] += back * self.body_back * np.array([0.0, 0.3, 0.3, 0.1])
        spine = self.basis @ ctrl
        hh = self.half_height * (1 - self.protrude_thin * prot * np.linspace(0, 1, len(spine)) ** 2)
        lingual = to_jaw(self.upper_edge + [0.0, 0.0, self.upper_lingual_z - self.upper_edge[2]])
        spine, hh = self._thread(spine, hh, to_jaw(self.upper_edge), float(lingual[2]))
        hh = np.minimum(hh, 0.85 * _bend_radius(spine))  # a tight bend must not fold the section
        hw = self.half_width * (1 + self.protrude_widen * prot * np.linspace(0, 1, len(spine)) ** 3)
        verts = self.surface(spine, hh, np.minimum(hw, self.fit_width(spine, hh)))
        if jaw is None or jaw_deg == 0.0:
            return verts
        return jaw.rotate(verts, jaw_deg)

    def _thread(self, spine, hh, upper_edge, upper_lingual_z):
        """Keep the section clear of the lower incisor edge (below) and, where it passes
        under the upper incisors (not behind and above them, at the ridge), of the upper
        edge (above); thin it where the gap is too small.  All in the jaw's frame."""
        c = self.clearance
        over_lower = spine[:, 2] > self.lower_lingual_z - 1.0
        under_upper = (spine[:, 2] > upper_lingual_z - 1.0) & (spine[:, 1] < upper_edge[1] + 2.0)
        lo = self.lower_edge[1] + c
        hi = upper_edge[1] - c
        spine = spine.copy()
        bottom = 0.6 * hh  # the flattened underside
        lift = np.where(over_lower, lo - (spine[:, 1] - bottom), 0.0).clip(0, None)
        # Ease the lift in along the spine (a running maximum, then a short smoothing), so
        # the section does not kink where it starts to pass over the teeth.
        lift = np.maximum.accumulate(lift)
        spine[:, 1] += _smooth(lift, 4)
        room = np.where(under_upper & over_lower, hi - lo, np.inf)
        hh = np.minimum(hh, np.maximum(room, 0.4) / 1.6)
        drop = np.where(under_upper, (spine[:, 1] + hh) - hi, 0.0).clip(0, None)
        spine[:, 1] -= np.maximum(drop, _smooth(drop, 4))
        return spine, hh


def build_tongue(
    sec: Section, landmarks: dict, arches: dict, lower_teeth: np.ndarray, colour_top, colour_under
) -> tuple:
    """The tongue (its model and colours) placed behind the lower incisors, inside the lower
    arch (``lower_teeth``: the lower crowns' vertices, rest pose)."""
    lo, up = arches["teeth_lower"], arches["teeth_upper"]
    lo_edge = np.asarray(landmarks["lower_incisor_edge"], dtype=np.float64)
    up_edge = np.asarray(landmarks["upper_incisor_edge"], dtype=np.float64)
    length = sec.f("length", 25, 90)
    z_tip = lo["z_front"] - lo["thickness"] - sec.f("tip_behind_lower_incisors", 0, 10)
    y_tip = lo_edge[1] - sec.f("tip_below_lower_edge", -3, 12)
    ctrl = np.array(
        [
            [0.0, y_tip - sec.f("root_below_tip", 0, 40), z_tip - length],
            [0.0, y_tip - sec.f("back_below_tip", -10, 30), z_tip - 0.72 * length],
            [0.0, y_tip + sec.f("dorsum_above_tip", -10, 20), z_tip - 0.45 * length],
            [0.0, y_tip + sec.f("blade_above_tip", -10, 15), z_tip - 0.18 * length],
            [0.0, y_tip, z_tip],
        ]
    )
    n_s, n_p = sec.i("samples", 10, 120), sec.i("segments", 8, 64)
    s = np.linspace(0, 1, n_s) ** sec.f("tip_bunching", 0.4, 1.0)
    basis = _catmull_rom_basis(len(ctrl), s)
    spine = basis @ ctrl
    w_body, w_tip = sec.f("half_width", 5, 35), sec.f("tip_half_width", 1, 15)
    h_body, h_tip = sec.f("half_height", 2, 20), sec.f("tip_half_height", 0.5, 8)
    round_from = sec.f("round_from", 0.5, 0.98)
    prof = np.interp(s, [0, 0.25, 0.6, round_from], [0.75, 1.0, 1.0, 0.0])
    half_w = w_tip + (w_body - w_tip) * prof
    half_h = h_tip + (h_body - h_tip) * prof
    end = np.sqrt(np.clip(1 - ((s - round_from) / (1 - round_from)) ** 2, 0, 1))
    half_w = np.where(s > round_from, w_tip * end, half_w)
    half_h = np.where(s > round_from, h_tip * end, half_h)
    # Fit inside the lower arch: narrower than the crowns' lingual surfaces at each depth
    # (a table by depth, so a posed tongue that slides forward is narrowed too).
    clear = sec.f("arch_clearance", 0.2, 5)
    inner_z = np.arange(lower_teeth[:, 2].min() - 3.0, lower_teeth[:, 2].max() + 3.0, 0.5)
    inner_x = np.full(len(inner_z), 1e3)
    inner_top = np.full(len(inner_z), -1e3)
    for k, zk in enumerate(inner_z):
        band = np.abs(lower_teeth[:, 2] - zk) < 3.0
        if band.any():
            inner_x[k] = np.abs(lower_teeth[band, 0]).min() - clear
            inner_top[k] = lower_teeth[band, 1].max() + clear
    # A smooth limit (a running minimum over 6 mm, then smoothed), so the sides stay even.
    win = 6
    padded = np.pad(inner_x, win, mode="edge")
    inner_x = np.array([padded[k : k + 2 * win + 1].min() for k in range(len(inner_x))])
    inner_x = np.maximum(_smooth(inner_x, win), 0.5)
    half_w = np.minimum(half_w, np.interp(spine[:, 2], inner_z, inner_x))
    phi = np.linspace(0, 2 * np.pi, n_p, endpoint=False)
    sin = np.sin(phi)
    sin_flat = np.where(sin < 0, 0.6 * sin, sin)
    n_ring = n_s - 1
    faces = []
    for j in range(n_ring - 1):
        a = j * n_p + np.arange(n_p)
        b = (j + 1) * n_p + np.arange(n_p)
        faces += [
            np.stack([a, np.roll(a, -1), np.roll(b, -1)], -1),
            np.stack([a, np.roll(b, -1), b], -1),
        ]
    apex, root = n_ring * n_p, n_ring * n_p + 1
    last, first = (n_ring - 1) * n_p + np.arange(n_p), np.arange(n_p)
    faces += [
        np.stack([last, np.roll(last, -1), np.full(n_p, apex)], -1),
        np.stack([first, np.full(n_p, root), np.roll(first, -1)], -1),
    ]
    faces = np.vstack(faces)
    t = Tongue(
        ctrl=ctrl,
        basis=basis,
        half_width=half_w,
        half_height=half_h,
        cos_phi=np.cos(phi),
        sin_phi=sin_flat,
        faces=faces,
        vertices=np.zeros((0, 3)),
        tip_index=apex,
        alveolar=up_edge
        + [
            0.0,
            sec.f("ridge_above_upper_edge", 0, 15),
            -up["thickness"] - sec.f("ridge_behind_incisors", 0, 10),
        ],
        interdental_z=up["z_front"] + sec.f("protrude_beyond_incisors", -3, 10),
        upper_edge=up_edge,
        upper_lingual_z=up["z_front"] - up["thickness"],
        lower_edge=lo_edge,
        lower_lingual_z=lo["z_front"] - lo["thickness"],
        clearance=sec.f("teeth_clearance", 0.1, 3),
        body_raise=sec.f("body_raise", 0, 25),
        body_back=sec.f("body_back", 0, 25),
        protrude_thin=sec.f("protrude_thinning", 0, 0.9),
        protrude_widen=sec.f("protrude_widening", 0, 1.5),
        tip_weights=sec.vec("tip_weights", 5, 0, 1),
        inner_z=inner_z,
        inner_x=inner_x,
        inner_top=inner_top,
    )
    t.vertices = t.surface(spine, half_h)
    # Orient outward.
    v = t.vertices
    fc = v[faces].mean(axis=1)
    nrm = np.cross(v[faces[:, 1]] - v[faces[:, 0]], v[faces[:, 2]] - v[faces[:, 0]])
    centre_of = spine[np.clip(np.searchsorted(spine[:, 2], fc[:, 2]), 0, len(spine) - 1)]
    if np.sum(np.einsum("ij,ij->i", nrm, fc - centre_of)) < 0:
        t.faces = faces[:, ::-1]
    under = np.concatenate([np.tile(sin < -0.2, n_ring), [False, True]])
    col = np.where(under[:, None], np.asarray(colour_under), np.asarray(colour_top))
    # The back of the tongue lies in the shadow of the mouth: darker toward the root.
    shade = sec.f("back_shade", 0, 1)
    along = np.concatenate([np.repeat(s[:-1], n_p), [1.0, 0.0]])
    col = col * (1 - shade * (1 - along) ** 1.5)[:, None]
    return t, col
