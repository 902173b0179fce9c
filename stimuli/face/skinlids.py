"""Eyelids made of the face's own skin: the upper lid turns down over the eyeball.

For a mesh whose lids are part of its skin (the MakeHuman head), a blink must close that skin,
not a separate shell.  Each upper lid is a weighted rotation about the horizontal axis through
the eyeball centre (design: "eyelids rotate about a horizontal axis through the eyeball
centre"), like the jaw's weighted rotation:

* Around each eye, skin points are taken in eye coordinates: ``u`` lateral (mm, + away from
  the nose), elevation ``phi`` (degrees, up from the line of sight, ``atan2(y, z)``) and
  radius ``r``.  The *outer* lid skin lies beyond ``ball_radius + 1.5`` mm.
* In bins of ``u`` (every 1 mm, ``bin_half_mm`` either side: wider than the mesh's column
  spacing, so every bin holds the margin's vertices) the upper margin ``phi_up(u)`` is the lowest outer point above the
  line of sight and the lower margin ``phi_low(u)`` the highest below it; the angle that
  closes the fissure there is ``theta(u) = phi_up - phi_low + overlap_deg``.
* ``theta`` is widened by a running maximum over 5 bins, so the corners close too.
* A point above the margin turns by ``close * theta(u) * p`` degrees, where ``p`` is 1 up to
  ``hold_deg`` above the margin and falls to 0 with a half cosine at ``fold_deg`` (the lid's
  fold under the brow: the skin there stretches rather than slides); the lid's inner surface,
  folded into the socket behind the margin, turns with the margin.  ``lift`` (levator
  palpebrae) turns the same skin up by ``raise_deg * p``.  The lower lid stays.

Because every point keeps its distance from the eyeball centre, the lid slides over the
eyeball without cutting it.  Points attached to the lid margin (the upper lashes) turn with
``p = 1``.  The weights depend only on the rest mesh and are computed once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stimuli.muscles.hinge import rotate_about_axis

AXIS = np.array([1.0, 0.0, 0.0])


@dataclass(frozen=True)
class SkinLid:
    """One upper lid.

    Attributes
    ----------
    side : ``"l"`` or ``"r"``.
    pivot : (3,) float64 mm, the eyeball centre.
    index : (K,) int64, the skin vertices that move.
    close_deg : (K,) float64, each one's turn at ``close = 1`` (degrees).
    raise_deg : (K,) float64, its turn at ``lift = 1`` (degrees, upward).
    theta_u : (B,) float64 closing angle per ``u`` bin; ``u_bins`` (B,) their centres (mm).
    margin_phi, margin_r, lower_phi, lower_r : (B,) the upper and lower margins per bin
        (elevation in degrees, distance from the eyeball centre in mm).
    """

    side: str
    pivot: np.ndarray
    index: np.ndarray
    close_deg: np.ndarray
    raise_deg: np.ndarray
    u_bins: np.ndarray
    theta_u: np.ndarray
    margin_phi: np.ndarray
    margin_r: np.ndarray
    lower_phi: np.ndarray
    lower_r: np.ndarray

    def margin_points(self, u: np.ndarray, upper: bool = True) -> np.ndarray:
        """(M, 3) mm points of the upper (or lower) lid margin at lateral offsets ``u``."""
        phi = np.radians(np.interp(u, self.u_bins, self.margin_phi if upper else self.lower_phi))
        r = np.interp(u, self.u_bins, self.margin_r if upper else self.lower_r)
        x = u * (1.0 if self.side == "l" else -1.0)
        return self.pivot + np.stack([x, r * np.sin(phi), r * np.cos(phi)], axis=1)

    def turn(self, points: np.ndarray, close: float, lift: float, angles=None) -> np.ndarray:
        """``points`` (M, 3) turned by ``close * close_deg - lift * raise_deg`` (or the given
        per-point ``angles`` pair); returns a new (M, 3) array."""
        c_deg, r_deg = (self.close_deg, self.raise_deg) if angles is None else angles
        angle = np.radians(close * c_deg - lift * r_deg)
        return rotate_about_axis(points, self.pivot, AXIS, angle)

    def apply(self, skin: np.ndarray, close: float, lift: float) -> np.ndarray:
        """The skin with this lid closed by ``close`` and raised by ``lift`` (both 0..1)."""
        if close == 0.0 and lift == 0.0:
            return skin
        out = skin.copy()
        out[self.index] = self.turn(skin[self.index], close, lift)
        return out

    def margin_angles(self, points: np.ndarray, raise_full: float) -> tuple:
        """(close_deg, raise_deg) for points fixed to the margin (lashes): ``theta(u)``."""
        u = (points[:, 0] - self.pivot[0]) * (1.0 if self.side == "l" else -1.0)
        theta = np.interp(u, self.u_bins, self.theta_u)
        return theta, np.full(len(points), raise_full)


def _smooth(values: np.ndarray, passes: int = 2) -> np.ndarray:
    v = values.copy()
    for _ in range(passes):
        v[1:-1] = 0.25 * v[:-2] + 0.5 * v[1:-1] + 0.25 * v[2:]
    return v


def build_skin_lid(
    skin: np.ndarray,
    side: str,
    centre: np.ndarray,
    *,
    ball_radius: float,
    reach_mm: float = 24.0,
    hold_deg: float = 6.0,
    fold_deg: float = 26.0,
    overlap_deg: float = 2.0,
    raise_deg: float = 10.0,
    bin_half_mm: float = 1.5,
) -> SkinLid:
    """Weights of one upper lid on ``skin`` ((N, 3) mm, rest pose); see the module docstring."""
    sign = 1.0 if side == "l" else -1.0
    d = skin - centre
    r = np.linalg.norm(d, axis=1)
    u = d[:, 0] * sign
    phi = np.degrees(np.arctan2(d[:, 1], d[:, 2]))
    near = (r < reach_mm) & (d[:, 2] > -2.0) & (np.abs(d[:, 0]) < reach_mm)
    outer = near & (r > ball_radius + 1.5)
    bins = np.arange(-np.floor(reach_mm), np.floor(reach_mm) + 1.0)
    up, low, r_up, r_low = (np.full(len(bins), np.nan) for _ in range(4))
    for k, b in enumerate(bins):
        in_bin = outer & (np.abs(u - b) <= bin_half_mm)
        above = np.flatnonzero(in_bin & (phi > 0))
        below = np.flatnonzero(in_bin & (phi < 0))
        if above.size and below.size:
            a, z = above[np.argmin(phi[above])], below[np.argmax(phi[below])]
            up[k], low[k], r_up[k], r_low[k] = phi[a], phi[z], r[a], r[z]
    ok = np.isfinite(up)
    if not ok.any():
        raise ValueError(f"no eye opening found around the {side} eye centre")
    up, low, r_up, r_low = (np.interp(bins, bins[ok], v[ok]) for v in (up, low, r_up, r_low))
    # Beyond the fissure's corners the margins meet (theta -> overlap).
    span = bins[ok]
    opening = np.clip(up - low, 0.0, None)
    opening[(bins < span.min()) | (bins > span.max())] = 0.0
    # Widened by 2 bins each way (a running maximum), so the corners close too.
    padded = np.pad(opening, 2, mode="edge")
    opening = _smooth(np.max(np.stack([padded[k : k + len(bins)] for k in range(5)]), axis=0))
    theta = opening + overlap_deg * (opening > 0)
    margin = np.interp(u, bins, up)
    above = phi - margin
    p = np.where(
        above <= hold_deg,
        1.0,
        0.5 * (1.0 + np.cos(np.pi * np.clip((above - hold_deg) / (fold_deg - hold_deg), 0, 1))),
    )
    inner = near & (r <= ball_radius + 1.5) & (phi > 0)
    moving = (near & (above >= -0.5) & (phi > 0) & (p > 0)) | inner
    # Fade out toward the fissure's corners and the edge of the reach.
    theta_v = np.interp(u, bins, theta)
    fade = np.clip((reach_mm - r[moving]) / 4.0, 0.0, 1.0)
    index = np.flatnonzero(moving)
    p_m = np.where(inner[moving], 1.0, p[moving]) * fade
    return SkinLid(
        side=side,
        pivot=np.asarray(centre, dtype=np.float64),
        index=index,
        close_deg=theta_v[moving] * p_m,
        raise_deg=raise_deg * p_m,
        u_bins=bins,
        theta_u=theta,
        margin_phi=up,
        margin_r=r_up,
        lower_phi=low,
        lower_r=r_low,
    )


@dataclass(frozen=True)
class LidRig:
    """Both upper lids of the skin, and the parts fixed to their margins (lashes).

    ``attached`` maps a part name to ``(lid index per vertex (M,) int: 0, 1 or -1 for none,
    close_deg (M,), raise_deg (M,))``.
    """

    lids: tuple[SkinLid, ...]
    attached: dict

    def pose_skin(self, skin: np.ndarray, close: dict, lift: dict) -> np.ndarray:
        """Skin (N, 3) with each lid turned; ``close``/``lift`` map side -> 0..1."""
        for lid in self.lids:
            skin = lid.apply(skin, close[lid.side], lift[lid.side])
        return skin

    def pose_part(self, name: str, rest: np.ndarray, close: dict, lift: dict) -> np.ndarray:
        """An attached part's (M, 3) vertices with the lids."""
        which, c_deg, r_deg = self.attached[name]
        out = np.array(rest, dtype=np.float64, copy=True)
        for k, lid in enumerate(self.lids):
            sel = which == k
            if sel.any() and (close[lid.side] or lift[lid.side]):
                out[sel] = lid.turn(
                    rest[sel], close[lid.side], lift[lid.side], (c_deg[sel], r_deg[sel])
                )
        return out

    @staticmethod
    def attach(lids: tuple[SkinLid, ...], points: np.ndarray, upper: np.ndarray) -> tuple:
        """The attachment of ``points`` (M, 3): to the nearer eye's lid where ``upper`` (M,)
        bool is set (upper lashes), else to nothing."""
        which = np.full(len(points), -1, dtype=np.int64)
        c_deg, r_deg = np.zeros(len(points)), np.zeros(len(points))
        dist = np.stack([np.linalg.norm(points - lid.pivot, axis=1) for lid in lids])
        nearest = np.argmin(dist, axis=0)
        for k, lid in enumerate(lids):
            sel = upper & (nearest == k)
            which[sel] = k
            c, r = lid.margin_angles(points[sel], float(lid.raise_deg.max(initial=0.0)))
            c_deg[sel], r_deg[sel] = c, r
        return which, c_deg, r_deg
