"""Contact on the posed face: lips never pass through each other or the teeth, and
``lip_closure`` = 1 really closes them.  Everything is measured on ``Face.pose`` output; the
"inside the teeth" check is an independent ray-casting test against the teeth's own meshes.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import stimuli.face
from stimuli.face.contact import ToothArch
from stimuli.face.loader import load_face
from visemes.errors import LipstimError

DEFAULT_TOML = Path(stimuli.face.__file__).parent / "data" / "default.toml"
ROUND = {"orbicularis_oris": 1.0}
SPREAD = {"risorius_l": 0.7, "risorius_r": 0.7}


def pair_gaps(face, skin: np.ndarray) -> np.ndarray:
    """Inner-lip gap (mm, along +y) of every upper/lower contour pair."""
    up = face.landmarks["upper_lip_contour_index"]
    lo = face.landmarks["lower_lip_contour_index"]
    return skin[up, 1] - skin[lo, 1]


def inside_mesh(points: np.ndarray, verts: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(M,) bool: the point is inside the closed triangle mesh (ray parity, Moller-Trumbore).

    The ray is slightly tilted off the axes so it does not run along the mesh's edges.
    """
    out = np.zeros(len(points), dtype=bool)
    lo, hi = verts.min(axis=0), verts.max(axis=0)
    cand = np.flatnonzero(np.all((points >= lo) & (points <= hi), axis=1))
    if cand.size == 0:
        return out
    ray = np.array([0.0123, 0.0217, 1.0])
    ray /= np.linalg.norm(ray)
    a, b, c = verts[faces[:, 0]], verts[faces[:, 1]], verts[faces[:, 2]]
    e1, e2 = b - a, c - a
    h = np.cross(ray, e2)
    det = np.einsum("ij,ij->i", e1, h)
    ok = np.abs(det) > 1e-12
    a, e1, e2, h, det = a[ok], e1[ok], e2[ok], h[ok], det[ok]
    for chunk in np.array_split(cand, max(1, cand.size // 500)):
        s = points[chunk][:, None, :] - a[None]
        u = np.einsum("pfj,fj->pf", s, h) / det
        q = np.cross(s, e1[None])
        v = (q @ ray) / det
        t = np.einsum("pfj,fj->pf", q, e2) / det
        hits = (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
        out[chunk] = hits.sum(axis=1) % 2 == 1
    return out


def skin_in_teeth(face, posed: dict) -> int:
    """How many skin vertices lie inside either posed tooth arch."""
    skin = posed["skin"]
    return sum(
        int(inside_mesh(skin, posed[name], face.parts[name].faces).sum())
        for name in ("teeth_upper", "teeth_lower")
    )


def face_variant(tmp_path: Path, name: str, old: str, new: str):
    """A face built from default.toml with one line replaced."""
    text = DEFAULT_TOML.read_text()
    assert old in text, old
    path = tmp_path / f"{name}.toml"
    path.write_text(text.replace(old, new))
    return load_face(path)


@pytest.fixture(scope="module")
def buck_face(tmp_path_factory):
    """A face whose incisors stand in the lips at rest (setback -2 mm: the upper incisors'
    labial face 2 mm in front of the lips' inner edge): the teeth constraint has real work to
    do on it."""
    tmp = tmp_path_factory.mktemp("buck")
    return face_variant(tmp, "buck", "setback = 7.5 ", "setback = -2.0 ")


# --- lips vs lips, closure -------------------------------------------------------------------


@pytest.mark.parametrize("jaw", [0.0, 3.0, 6.0])
@pytest.mark.parametrize("oo", [0.0, 1.0])
@pytest.mark.parametrize("ris", [0.0, 0.7])
def test_closure_closes_the_lips(face, jaw, oo, ris):
    values = {"jaw_deg": jaw, "orbicularis_oris": oo, "risorius_l": ris, "risorius_r": ris}
    skin = face.pose({**values, "lip_closure": 1.0})["skin"]
    assert 0.0 <= face.lip_aperture(skin) <= 0.5  # closure: measured gap <= 0.5 mm
    gaps = pair_gaps(face, skin)
    assert gaps.min() >= 0.0 and gaps.max() <= 0.5  # along the whole contour, not only mid


def central_pairs(face, fraction: float = 0.8) -> np.ndarray:
    """Contour pairs within the central ``fraction`` of the mouth's width (near the corners
    the jaw weight falls off and the lips part only a little)."""
    rest = face.parts["skin"].vertices
    up = face.landmarks["upper_lip_contour_index"]
    half = 0.5 * face.lip_width(rest)
    return np.abs(rest[up, 0]) < fraction * half


def test_closure_has_something_to_close(face):
    # Not vacuous: without closure the jaw's 6 deg opens the lips by several mm (rounded).
    open_ = face.pose({"jaw_deg": 6.0, **ROUND})["skin"]
    assert face.lip_aperture(open_) > 5.0
    assert pair_gaps(face, open_)[central_pairs(face)].min() > 0.5


def test_partial_closure_scales_the_gap(face):
    # lip_closure c leaves (1 - c) of every open gap: c = 0.5 at jaw 6 halves the aperture.
    open_ = face.pose({"jaw_deg": 6.0})["skin"]
    half = face.pose({"jaw_deg": 6.0, "lip_closure": 0.5})["skin"]
    assert face.lip_aperture(half) == pytest.approx(face.lip_aperture(open_) / 2, abs=1e-9)
    np.testing.assert_allclose(pair_gaps(face, half), pair_gaps(face, open_) / 2, atol=1e-9)


def test_closure_is_mostly_the_lower_lip_rising(face):
    values = {"jaw_deg": 6.0, **ROUND}
    open_ = face.pose(values)["skin"]
    shut = face.pose({**values, "lip_closure": 1.0})["skin"]
    up = int(face.landmarks["upper_lip_inner_index"])
    lo = int(face.landmarks["lower_lip_inner_index"])
    rise = shut[lo, 1] - open_[lo, 1]
    drop = open_[up, 1] - shut[up, 1]
    assert rise > 0 and drop > 0
    assert rise >= 2 * drop  # the lower lip does most of it (70 % with the shipped table)
    assert open_[lo, 1] < shut[lo, 1] < open_[up, 1]  # they meet between where they were
    # The opening jaw swung the lower lip back; closed, it has come forward to meet the upper
    # lip in depth as well, so no slot shows from the side.
    assert open_[up, 2] - open_[lo, 2] > 4.0
    assert shut[lo, 2] > open_[lo, 2] + 2.0
    up_all = face.landmarks["upper_lip_contour_index"]
    lo_all = face.landmarks["lower_lip_contour_index"]
    assert np.linalg.norm(shut[up_all] - shut[lo_all], axis=1).max() <= 0.5


def test_lips_never_interpenetrate_over_a_grid(face):
    # Every contour pair, for jaw angles across the channel range (-2 deg clenches the lower lip
    # up into the upper one) and combinations of lip muscles and closure.
    raw = face.skin_model.deform({}, jaw_deg=-2.0)
    assert pair_gaps(face, raw).min() < -2.0  # the muscle model alone does interpenetrate
    jaws = [-2.0, -1.0, -0.3, 0.0, 0.5, 3.0, 6.0, 10.0, 14.0, 20.0, 25.0]
    for jaw, oo, ris, zyg, c in itertools.product(
        jaws, (0.0, 0.5, 1.0), (0.0, 0.7, 1.0), (0.0, 1.0), (0.0, 0.5, 1.0)
    ):
        values = {
            "jaw_deg": jaw,
            "orbicularis_oris": oo,
            "risorius_l": ris,
            "risorius_r": ris,
            "zygomatic_major_l": zyg,
            "zygomatic_major_r": zyg,
            "lip_closure": c,
        }
        skin = face.pose(values)["skin"]
        assert pair_gaps(face, skin).min() >= 0.0, values
        assert face.lip_aperture(skin) >= 0.0, values


@settings(max_examples=40, deadline=None)
@given(
    jaw=st.floats(-2.0, 30.0),
    acts=st.lists(st.floats(0.0, 1.0), min_size=5, max_size=5),
    closure=st.floats(0.0, 1.0),
)
def test_lips_never_interpenetrate_property(face, jaw, acts, closure):
    names = ("orbicularis_oris", "risorius_l", "risorius_r", "zygomatic_major_l")
    values = dict(zip(names, acts, strict=False))
    values.update(zygomatic_major_r=acts[4], jaw_deg=jaw, lip_closure=closure)
    skin = face.pose(values)["skin"]
    assert pair_gaps(face, skin).min() >= 0.0


def test_closure_zero_changes_nothing_when_lips_are_apart(face):
    # Where nothing interpenetrates, closure 0 (or no lip_closure channel) leaves the lips as
    # the muscle model + jaw put them: only the teeth constraint (which keeps the lips' inner
    # lining off the teeth) can have moved anything, vertex for vertex.
    for jaw, acts in itertools.product((0.0, 3.0, 6.0, 14.0, 25.0), ({}, ROUND, SPREAD)):
        raw = face.skin_model.deform(acts, jaw_deg=jaw)
        assert pair_gaps(face, raw).min() >= 0.0
        without = face.pose({**acts, "jaw_deg": jaw})["skin"]
        zero = face.pose({**acts, "jaw_deg": jaw, "lip_closure": 0.0})["skin"]
        teeth_only = face.contact.push_off_teeth(raw.copy(), jaw)
        np.testing.assert_array_equal(without, teeth_only)
        np.testing.assert_array_equal(zero, teeth_only)
        # At rest nothing at all touches the teeth.
        if jaw == 0.0 and not acts:
            np.testing.assert_array_equal(without, raw)


def test_closure_correction_is_smooth(generated_face):
    # On the generated face's wide slit, at 0.6-0.9 mm contour spacing.  (On the MakeHuman
    # talker a strong /u/ leaves a round opening 15 mm wide, whose closure falls from 8 mm at
    # its middle to 0 at its sides over 4 mm: the opening's own shape, not a kink.)
    face = generated_face
    # Closing from jaw 6 with rounding moves the lower inner midline by several mm (up and
    # forward) and the upper by a few.  A kink would put most of that on one mesh edge;
    # spread over the lip, no contour edge carries more than 2 mm and no edge 40 % of the
    # largest move, and the closed lip line has no corner (second difference of its height
    # along the contour <= 0.4 mm at 0.6-0.9 mm spacing).
    values = {"jaw_deg": 6.0, **ROUND}
    open_ = face.pose(values)["skin"]
    shut = face.pose({**values, "lip_closure": 1.0})["skin"]
    move = shut - open_
    up = face.landmarks["upper_lip_contour_index"]
    lo = face.landmarks["lower_lip_contour_index"]
    size = np.linalg.norm(move, axis=1)
    assert size[lo].max() > 7.0 and size[up].max() > 3.0
    for contour in (up, lo):
        assert np.linalg.norm(np.diff(move[contour], axis=0), axis=1).max() <= 2.0
    # (0.4 mm: the closed line follows the lips' opening, which falls off toward the corners)
    assert np.abs(np.diff(shut[up, 1], 2)).max() <= 0.4
    faces = face.parts["skin"].faces
    edges = np.vstack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    rest = face.parts["skin"].vertices
    length = np.linalg.norm(rest[edges[:, 0]] - rest[edges[:, 1]], axis=1)
    step = np.linalg.norm(move[edges[:, 0]] - move[edges[:, 1]], axis=1)
    assert step.max() <= 0.4 * size.max()
    # ... and nowhere does the move change faster than 2 mm per mm of lip (a kink would).
    assert (step[length > 0] / length[length > 0]).max() <= 2.0
    # The lip follows its contour: the outer lower-lip vertices within 1.5 mm below the inner
    # midline at rest move by at least 90 % of the contour's move.
    corr = move[:, 1]
    rest = face.parts["skin"].vertices
    mid_lo = int(face.landmarks["lower_lip_inner_index"])
    below = np.flatnonzero(
        (np.abs(rest[:, 0]) < 0.1)
        & (rest[:, 1] < rest[mid_lo, 1] - 0.3)
        & (rest[:, 1] > rest[mid_lo, 1] - 1.5)
        & (rest[:, 2] > rest[mid_lo, 2] - 0.5)
    )
    assert below.size >= 1
    assert corr[below].min() >= 0.9 * corr[mid_lo]


def test_lip_closure_channel_is_checked(face):
    for bad in (1.5, -0.2, math.nan):
        with pytest.raises(LipstimError, match="lip_closure"):
            face.pose({"lip_closure": bad})


# --- lips vs teeth ---------------------------------------------------------------------------


def test_inside_mesh_helper(face):
    teeth = face.parts["teeth_upper"]
    # The first crown (a left central incisor) is its own closed surface: its vertex
    # centroid is inside it, and a point 10 mm in front of it is outside.
    crown = np.unique(teeth.faces[: len(teeth.faces) // 28])
    centre = teeth.vertices[crown].mean(axis=0)
    front = centre + [0.0, 0.0, 10.0]
    assert inside_mesh(np.array([centre, front]), teeth.vertices, teeth.faces).tolist() == [
        True,
        False,
    ]


@pytest.mark.parametrize("acts", [{}, ROUND, SPREAD], ids=["neutral", "rounded", "spread"])
def test_no_skin_inside_the_teeth_over_the_jaw_sweep(face, acts):
    for jaw, c in itertools.product(np.arange(0.0, 25.1, 5.0), (0.0, 1.0)):
        posed = face.pose({**acts, "jaw_deg": float(jaw), "lip_closure": c})
        assert skin_in_teeth(face, posed) == 0, (acts, jaw, c)


@pytest.mark.parametrize("acts", [{}, ROUND, SPREAD], ids=["neutral", "rounded", "spread"])
def test_teeth_push_lips_out_on_a_face_with_protruding_teeth(buck_face, acts):
    face = buck_face
    # Not vacuous: the muscle model alone leaves lips inside these teeth.
    raw = dict(face.pose({**acts, "jaw_deg": 0.0}))
    raw["skin"] = face.skin_model.deform(acts, jaw_deg=0.0)
    if not acts:
        assert skin_in_teeth(face, raw) > 100
    for jaw, c in itertools.product(np.arange(0.0, 25.1, 5.0), (0.0, 1.0)):
        posed = face.pose({**acts, "jaw_deg": float(jaw), "lip_closure": c})
        assert skin_in_teeth(face, posed) == 0, (acts, jaw, c)
        assert pair_gaps(face, posed["skin"]).min() >= 0.0  # and the lips still do not cross


@settings(max_examples=12, deadline=None)
@given(
    jaw=st.floats(-2.0, 30.0),
    acts=st.lists(st.floats(0.0, 1.0), min_size=5, max_size=5),
    closure=st.sampled_from([0.0, 0.3, 1.0]),
)
def test_no_skin_inside_protruding_teeth_property(buck_face, jaw, acts, closure):
    names = ("orbicularis_oris", "risorius_l", "risorius_r", "zygomatic_major_l")
    values = dict(zip(names, acts, strict=False))
    values.update(zygomatic_major_r=acts[4], jaw_deg=jaw, lip_closure=closure)
    posed = buck_face.pose(values)
    assert skin_in_teeth(buck_face, posed) == 0
    assert pair_gaps(buck_face, posed["skin"]).min() >= 0.0


def test_teeth_push_is_smooth_and_forward(buck_face):
    face = buck_face
    faces = face.parts["skin"].faces
    edges = np.vstack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    for jaw in (0.0, 5.0, 15.0):
        lips_only = face.contact.close_lips(face.skin_model.deform({}, jaw_deg=jaw), 0.0)
        push = face.pose({"jaw_deg": jaw})["skin"] - lips_only
        size = np.linalg.norm(push, axis=1)
        assert size.max() > 3.0  # the incisors stand in the lips and the chin
        assert np.all(push[:, 1] == 0.0)  # horizontal: lip gaps are untouched
        assert np.all(push[size > 0, 2] > 0.0)  # out to the front, never into the mouth
        # Draped, not stepped: the push eases in over the taper, changing by at most 2 mm
        # per mm of skin (here the incisors stand 5 mm deep in the chin: most of the push
        # falls within the taper band below the lower crowns).
        step = np.linalg.norm(push[edges[:, 0]] - push[edges[:, 1]], axis=1)
        rest = face.parts["skin"].vertices
        length = np.linalg.norm(rest[edges[:, 0]] - rest[edges[:, 1]], axis=1)
        assert step.max() <= 0.75 * size.max()
        assert (step[length > 0] / length[length > 0]).max() <= 2.0


def test_tooth_arch_foot_is_the_closest_point():
    arch = ToothArch(half_width=23.0, depth=30.0, thickness=5.0, y_top=0, y_bottom=-10, z_front=80)
    rng = np.random.default_rng(5)
    x = rng.uniform(-30, 30, 400)
    pts = np.stack([x, np.zeros_like(x), arch.front_z(x) + rng.uniform(-4.0, 15.0, 400)], -1)
    x0, d = arch.foot(pts)
    fine = np.linspace(-40, 40, 200_001)
    curve = np.stack([fine, arch.front_z(fine)], -1)
    for p, xf, df in zip(pts[::20], x0[::20], d[::20], strict=True):
        dist = np.hypot(curve[:, 0] - p[0], curve[:, 1] - p[2])
        best = int(np.argmin(dist))
        assert xf == pytest.approx(fine[best], abs=1e-3)
        assert abs(df) == pytest.approx(dist[best], abs=1e-6)
        assert (df > 0) == (p[2] > arch.front_z(p[0]))


def test_tooth_arch_matches_the_built_teeth(generated_face):
    face = generated_face
    # The analytic box the constraint uses holds the crowns the face is built with: no crown
    # vertex lies in front of the arch's front parabola (by more than a rounding error), and
    # the central incisors' labial faces lie on it.
    from stimuli.face.builtin import build_head
    from visemes.datafiles import load_table

    _, _, info = build_head(load_table("stimuli.face", "default"))
    for name in ("teeth_upper", "teeth_lower"):
        arch = ToothArch(**info["teeth_arches"][name])
        v = face.parts[name].vertices
        _, d = arch.foot(v)
        assert d.max() < 0.02, name
        assert v[:, 1].min() >= arch.y_bottom - 1e-9 and v[:, 1].max() <= arch.y_top + 1e-9
        labial = (np.abs(v[:, 0]) < 4.25) & (d > -0.2)  # the central incisors' faces
        assert labial.sum() >= 4, name


# --- the [contact] table -------------------------------------------------------------------


def test_contact_table_errors_cite_file_and_key(tmp_path):
    with pytest.raises(LipstimError, match=r"bad1\.toml: key 'contact\.lower_share'.*outside"):
        face_variant(tmp_path, "bad1", "lower_share = 0.7 ", "lower_share = 1.7 ")
    with pytest.raises(LipstimError, match=r"bad2\.toml: key 'contact\.teeth_soft_mm'.*> 0"):
        face_variant(tmp_path, "bad2", "teeth_soft_mm = 1.0 ", "teeth_soft_mm = 0.0 ")
    with pytest.raises(LipstimError, match=r"bad3\.toml: key 'contact\.upper_spread_mm'.*missing"):
        face_variant(tmp_path, "bad3", "upper_spread_mm = 8.0 ", "")
    with pytest.raises(LipstimError, match=r"bad4\.toml: key 'contact\.margin'.*unknown"):
        face_variant(tmp_path, "bad4", "[contact]\n", "[contact]\nmargin = 1\n")


def test_contact_parameters_are_recorded(face):
    # They go into the stimulus sidecar with the rest of the rig.
    assert face.rig["contact"]["lower_share"] == 0.7
    assert set(face.rig["contact"]) >= {"teeth_margin_mm", "upper_spread_mm"}
