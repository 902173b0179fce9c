"""No self-intersections in the lip and mouth region: at rest, with the jaw at 25
degrees, with the lips fully closed, over a jaw sweep and in the speech poses; and the mesh
checks themselves on cases worked by hand."""

from __future__ import annotations

import numpy as np
import pytest

from stimuli.face.geometry import (
    boundary_loops,
    combine,
    faces_in_box,
    intersecting_pairs,
    min_point_triangle_distance,
    point_triangle_distance,
)
from stimuli.face.loader import load_face

PRESETS = ("default", "adult_female", "adult_male", "child")
MOUTH_PARTS = ("skin", "mouth", "teeth_upper", "teeth_lower", "tongue")


def test_intersection_check_on_hand_worked_cases():
    t = np.array([[0.0, 0, 0], [2, 0, 0], [0, 2, 0]])
    faces = np.array([[0, 1, 2], [3, 4, 5]])
    piercing = np.vstack([t, [[0.5, 0.5, -1], [0.5, 0.5, 1], [1.5, 1.5, 1]]])
    apart = np.vstack([t, t + [0, 0, 0.5]])
    touching = np.vstack([t, [[2.0, 0, 0], [0, 2, 0], [2, 2, 0]]])  # shares an edge position
    corner = np.vstack([t, [[0.0, 0, 0], [-1, 0, 1], [-1, 0, -1]]])  # meets at a vertex
    assert intersecting_pairs(piercing, faces).tolist() == [[0, 1]]
    assert intersecting_pairs(apart, faces).size == 0
    assert intersecting_pairs(touching, faces).size == 0
    assert intersecting_pairs(corner, faces).size == 0


def test_point_triangle_distance_on_hand_worked_cases():
    v = np.array([[0.0, 0, 0], [2, 0, 0], [0, 2, 0]])
    f = np.array([[0, 1, 2]])
    pts = np.array([[0.5, 0.5, 3.0], [-1.0, -1.0, 0.0], [1.0, -2.0, 0.0], [2.0, 2.0, 0.0]])
    expect = [3.0, np.sqrt(2.0), 2.0, np.sqrt(2.0)]
    np.testing.assert_allclose(point_triangle_distance(pts, v, f), expect, atol=1e-12)


def test_min_point_triangle_distance_on_hand_worked_cases():
    # Two triangles: z = 0 and a copy 5 mm up; each point's nearest is worked out by hand.
    v = np.array([[0.0, 0, 0], [2, 0, 0], [0, 2, 0], [0, 0, 5], [2, 0, 5], [0, 2, 5]])
    f = np.array([[0, 1, 2], [3, 4, 5]])
    assert min_point_triangle_distance(np.array([[0.5, 0.5, 3.0]]), v, f) == 2.0  # to z = 5
    assert min_point_triangle_distance(np.array([[0.5, 0.5, 1.5]]), v, f) == 1.5  # to z = 0
    far = np.array([[10.0, 0, 0], [1.0, -2.0, 0.0], [3.0, 3.0, 2.5]])
    assert min_point_triangle_distance(far, v, f) == 2.0  # (1, -2, 0): to the edge y = 0
    with pytest.raises(ValueError):
        min_point_triangle_distance(np.zeros((0, 3)), v, f)


def test_min_point_triangle_distance_is_the_brute_force_minimum_on_the_lips_and_teeth(face):
    # The lower lip against the upper teeth in /afa/ (rest, open vowel, labiodental contact):
    # the pruned search gives exactly the brute force's minimum over all pairs (random
    # subsets of the lip, so the brute force stays quick); on the whole lip region it is at
    # most the brute force over the 300 lip points nearest the teeth, in any point order.
    from coarticulation.blending import make_tracks
    from visemes.parse import segments_from_input

    tracks = make_tracks(segments_from_input("a/f/a"), fps="30", method="waters-parke")
    region = np.asarray(face.landmarks["lower_lip_region_index"], dtype=int)
    teeth = face.parts["teeth_upper"].faces
    rng = np.random.default_rng(3)
    for n in (0, 12, 17):
        posed = face.pose(tracks.frame(n))
        lip, upper = posed["skin"][region], posed["teeth_upper"]
        sub = lip[rng.choice(len(lip), 300, replace=False)]
        brute = point_triangle_distance(sub, upper, teeth).min()
        assert min_point_triangle_distance(sub, upper, teeth) == brute
        near = lip[np.argsort(np.linalg.norm(lip - upper.mean(axis=0), axis=1))[:300]]
        whole = min_point_triangle_distance(lip, upper, teeth)
        assert whole <= point_triangle_distance(near, upper, teeth).min()
        assert whole == min_point_triangle_distance(lip[::-1], upper, teeth)


def test_boundary_loops_find_a_cut():
    # A 4x4 grid of quads with the middle one removed has two loops: outer (12) and hole (4).
    n = 5
    idx = np.arange(n * n).reshape(n, n)
    quads = [(j, i) for j in range(n - 1) for i in range(n - 1) if (j, i) != (2, 2)]
    faces = []
    for j, i in quads:
        a, b, c, d = idx[j, i], idx[j, i + 1], idx[j + 1, i + 1], idx[j + 1, i]
        faces += [[a, b, c], [a, c, d]]
    loops = boundary_loops(np.array(faces))
    assert [len(loop) for loop in loops] == [16, 4]
    assert set(loops[1].tolist()) == {idx[2, 2], idx[2, 3], idx[3, 3], idx[3, 2]}


def mouth_region(face, posed):
    lm = face.landmarks
    c = 0.5 * (lm["upper_lip_inner"] + lm["lower_lip_inner"])
    lo, hi = c - [45.0, 45.0, 70.0], c + [45.0, 35.0, 40.0]
    parts = {
        k: (posed[k], faces_in_box(posed[k], face.parts[k].faces, lo, hi)) for k in MOUTH_PARTS
    }
    return combine(parts)


def assert_clean(face, values):
    v, f, owner = mouth_region(face, face.pose(values))
    pairs = intersecting_pairs(v, f)
    names = [MOUTH_PARTS[k] for k in owner[pairs.ravel()]] if pairs.size else []
    assert pairs.size == 0, (values, sorted(set(names)), len(pairs))


@pytest.mark.parametrize("name", PRESETS)
def test_no_self_intersections_at_rest_open_and_closed(name):
    face = load_face(name)
    for values in (
        {},
        {"jaw_deg": 25.0},  # the widest opening
        {"jaw_deg": 6.0, "orbicularis_oris": 1.0, "lip_closure": 1.0},  # closed from open
        {"jaw_deg": 0.0, "lip_closure": 1.0},  # full closure
    ):
        assert_clean(face, values)


def test_no_self_intersections_in_speech_and_expressive_poses():
    face = load_face("default")
    for values in (
        {"jaw_deg": 14.0, "risorius_l": 0.1, "risorius_r": 0.1},  # AA
        {
            "jaw_deg": 3.0,
            "risorius_l": 0.7,
            "risorius_r": 0.7,
            "zygomatic_major_l": 0.3,
            "zygomatic_major_r": 0.3,
        },
        {"jaw_deg": 4.0, "orbicularis_oris": 1.0},  # UW
        {
            "jaw_deg": 2.0,
            "labiodental": 1.0,
            "levator_labii_superioris_l": 0.25,
            "levator_labii_superioris_r": 0.25,
        },
        {"jaw_deg": 5.0, "tongue_tip_protrude": 1.0},  # TH
        {"jaw_deg": 3.0, "tongue_tip_raise": 1.0},  # T
        {"jaw_deg": 4.0, "tongue_body_height": 1.0, "tongue_body_back": 0.6},  # K
        {"jaw_deg": 10.0, "zygomatic_major_l": 1.0, "zygomatic_major_r": 1.0},  # a laugh
    ):
        assert_clean(face, values)


def test_jaw_sweep_never_makes_lips_and_teeth_intersect():
    # 0-25 degrees in 2.5 degree steps, lips (skin) against both arches and the cavity.
    face = load_face("default")
    for jaw in np.arange(0.0, 25.01, 2.5):
        posed = face.pose({"jaw_deg": float(jaw)})
        v, f, owner = mouth_region(face, posed)
        keep = np.isin(
            owner, [MOUTH_PARTS.index(k) for k in ("skin", "teeth_upper", "teeth_lower")]
        )
        pairs = intersecting_pairs(v, f[keep])
        assert pairs.size == 0, jaw
