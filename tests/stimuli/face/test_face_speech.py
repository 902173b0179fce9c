"""Speech on every preset: /M/ closes the lips, /AA/ opens them, /F/ brings the lower
lip to the upper incisors, /TH/ puts the tongue tip between the incisors, /T/ raises it to the
ridge, /K/ raises and backs the tongue body; the eyelids close over the eyes.  Everything is
measured on the posed meshes.
"""

from __future__ import annotations

import numpy as np
import pytest

from stimuli.face.geometry import point_triangle_distance
from stimuli.face.loader import load_face
from stimuli.muscles.hinge import rotate_about_axis
from visemes.targets import load_targets

PRESETS = ("default", "adult_female", "adult_male", "child")


def target(symbol: str) -> dict:
    """The shipped table's values for ``symbol`` (visemes/data/targets.toml)."""
    return dict(load_targets()[symbol].values)


@pytest.fixture(scope="module", params=PRESETS)
def face(request):
    return load_face(request.param)


def gaps(face, skin):
    up = face.landmarks["upper_lip_contour_index"]
    lo = face.landmarks["lower_lip_contour_index"]
    return skin[up, 1] - skin[lo, 1]


def test_m_closes_the_lips(face):
    skin = face.pose(target("M"))["skin"]
    assert 0.0 <= face.lip_aperture(skin) <= 0.5
    assert gaps(face, skin).min() >= 0.0 and gaps(face, skin).max() <= 0.5


def test_aa_opens_the_lips(face):
    assert face.lip_aperture(face.pose(target("AA"))["skin"]) >= 8.0


def test_f_brings_the_lower_lip_to_the_upper_incisors(face):
    posed = face.pose(target("F"))
    skin = posed["skin"]
    lo = face.landmarks["lower_lip_region_index"]
    rest = face.parts["skin"].vertices
    central = lo[
        (np.abs(rest[lo, 0]) < 6.0) & (rest[lo, 2] > face.landmarks["upper_incisor_edge"][2] - 2)
    ]
    dist = point_triangle_distance(
        skin[central], posed["teeth_upper"], face.parts["teeth_upper"].faces
    )
    assert dist.min() <= 1.0
    # ... touching, not inside (the crowns are closed surfaces: ray parity).
    from test_face_contact import inside_mesh

    assert not inside_mesh(
        skin[central], posed["teeth_upper"], face.parts["teeth_upper"].faces
    ).any()
    assert gaps(face, skin).min() >= 0.0


def _edges(face, posed):
    up = face.landmarks["upper_incisor_edge"]
    lo_rest = face.landmarks["lower_incisor_edge"]
    jaw = face.jaws["teeth_lower"]
    theta = np.radians(posed_jaw(face, posed))
    lo = rotate_about_axis(lo_rest[None, :], jaw.pivot, jaw.axis, theta)[0]
    return up, lo


def posed_jaw(face, posed) -> float:
    """The jaw angle that turned the lower teeth (from one vertex, independent of the pose)."""
    rest = face.parts["teeth_lower"].vertices
    pivot, axis = face.jaws["teeth_lower"].pivot, face.jaws["teeth_lower"].axis
    a, b = rest[0] - pivot, posed["teeth_lower"][0] - pivot
    a, b = a - axis * (a @ axis), b - axis * (b @ axis)
    return float(np.degrees(np.arctan2(np.cross(a, b) @ axis, a @ b)))


def test_th_puts_the_tongue_tip_between_the_incisors(face):
    posed = face.pose(target("TH"))
    tip = posed["tongue"][face.tongue.tip_index]
    up, lo = _edges(face, posed)
    assert lo[1] < tip[1] < up[1]  # between the incisal edges (in height)
    assert tip[2] > up[2] + 0.5  # and out past the upper incisors' labial face: visible
    assert face.lip_aperture(posed["skin"]) > 3.0  # through parted lips


def test_t_raises_the_tip_to_the_ridge_behind_the_incisors(face):
    posed = face.pose(target("T"))
    rest = face.pose({"jaw_deg": posed_jaw(face, face.pose(target("T")))})
    tip, tip0 = posed["tongue"][face.tongue.tip_index], rest["tongue"][face.tongue.tip_index]
    up = face.landmarks["upper_incisor_edge"]
    ridge = face.tongue.alveolar
    assert np.linalg.norm(tip - ridge) < 3.0
    assert tip[1] > up[1] + 3.0 > tip0[1]  # above the incisal edge, where it was below
    lingual = face.tongue.upper_lingual_z
    assert tip[2] < lingual  # behind the upper incisors


def test_k_raises_and_backs_the_tongue_body(face):
    k = target("K")
    posed = face.pose(k)
    plain = face.pose({"jaw_deg": k["jaw_deg"]})
    body = posed["tongue"][:-2].reshape(-1, len(face.tongue.cos_phi), 3)
    base = plain["tongue"][:-2].reshape(-1, len(face.tongue.cos_phi), 3)
    top = np.argmax(face.tongue.sin_phi)
    rise = body[:, top, 1].max() - base[:, top, 1].max()
    back = base[:, top, 2][np.argmax(base[:, top, 1])] - body[:, top, 2][np.argmax(body[:, top, 1])]
    assert rise >= 5.0
    assert back >= 3.0


def _first_hit(origin, direction, parts):
    """Name of the part a ray hits first (Moller-Trumbore over all triangles)."""
    best, name = np.inf, None
    for part, (v, f) in parts.items():
        a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
        e1, e2 = b - a, c - a
        h = np.cross(direction, e2)
        det = np.einsum("ij,ij->i", e1, h)
        ok = np.abs(det) > 1e-12
        inv = np.where(ok, 1.0 / np.where(ok, det, 1), 0)
        s = origin - a
        u = np.einsum("ij,ij->i", s, h) * inv
        q = np.cross(s, e1)
        w = (q @ direction) * inv
        t = np.einsum("ij,ij->i", e2, q) * inv
        hit = ok & (u >= 0) & (w >= 0) & (u + w <= 1) & (t > 0)
        if hit.any() and t[hit].min() < best:
            best, name = t[hit].min(), part
    return name


def test_eyelids_close_over_the_eyes(face):
    # Rays from the front through the pupil and 3 mm above and below it hit the eyeball when
    # the lids are open and a lid (or the skin) when they are closed.
    eyes = face.eyes
    open_ = face.pose({})
    shut = face.pose({"eyelid_close_l": 1.0, "eyelid_close_r": 1.0})
    for side in ("l", "r"):
        c = eyes.centres[side]
        direction = np.array([0.0, 0.0, -1.0])
        for dy in (0.0, 3.0, -3.0):
            origin = c + [0.0, dy, 100.0]
            parts_open = {k: (open_[k], face.parts[k].faces) for k in ("eyes", "eyelids", "skin")}
            parts_shut = {k: (shut[k], face.parts[k].faces) for k in ("eyes", "eyelids", "skin")}
            assert _first_hit(origin, direction, parts_open) == "eyes", (side, dy)
            assert _first_hit(origin, direction, parts_shut) in ("eyelids", "skin"), (side, dy)
        # The lids ride on a shell outside the eyeball: they never cut it.
        for posed in (open_, shut):
            lid = posed["eyelids"][face.eyes.lids[side].weights > 0]
            assert (
                np.linalg.norm(lid - c, axis=1).min()
                > np.linalg.norm(face.parts["eyes"].vertices - c, axis=1).min()
            )


def test_upper_lid_covers_one_to_two_mm_of_the_iris(face):
    # The upper lid covers the top 1-2 mm of the iris at rest.  Measured along the
    # pupil's vertical: the iris top is the highest iris-coloured eyeball vertex there.
    eyes = face.eyes
    iris_col = face.parts["eyes"].colours
    for side in ("l", "r"):
        c = eyes.centres[side]
        v = face.parts["eyes"].vertices
        near = (np.abs(v[:, 0] - c[0]) < 0.6) & (v[:, 2] > c[2])
        sclera = np.max(iris_col, axis=0)
        dark = near & (iris_col.sum(axis=1) < 0.5 * sclera.sum())
        iris_top = v[dark, 1].max()
        margin = face.pose({})["eyelids"][eyes.margin_index[side]]
        m = margin[np.argmin(np.abs(margin[:, 0] - c[0]))]
        assert 1.0 <= iris_top - m[1] <= 2.2, side
