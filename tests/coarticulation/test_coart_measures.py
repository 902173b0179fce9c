"""Measurements on the deformed face, checked against hand-computed geometry."""

from __future__ import annotations

import numpy as np
import pytest

from stimuli.face import measures as m


def rotate_x(p, pivot, deg):
    a = np.radians(deg)
    rel = np.asarray(p) - pivot
    return pivot + [
        rel[0],
        rel[1] * np.cos(a) - rel[2] * np.sin(a),
        rel[1] * np.sin(a) + rel[2] * np.cos(a),
    ]


def test_rest_pose(face):
    rest = face.pose({})
    lm = face.landmarks
    assert m.lip_aperture_mm(face, rest) == 0.0
    assert m.min_lip_gap_mm(face, rest) == 0.0
    assert m.lip_protrusion_mm(face, rest) == 0.0
    assert m.jaw_deg(face, rest) == 0.0
    skin = face.parts["skin"].vertices
    corner_l, corner_r = (skin[int(lm[f"mouth_corner_{s}_index"])] for s in "lr")
    # The corners mirror each other about x = 0 (to 0.01 mm), so the width is twice |x|.
    assert corner_l[0] == pytest.approx(-corner_r[0], abs=0.01)
    assert m.lip_width_mm(face, rest) == pytest.approx(2 * abs(corner_l[0]), abs=0.02)
    # At rest the lower incisor edge sits above the upper one (overbite): negative gap.
    expect = lm["upper_incisor_edge"][1] - lm["lower_incisor_edge"][1]
    assert m.incisor_gap_mm(face, rest) == pytest.approx(expect) and expect < 0


@pytest.mark.parametrize("deg", [3.0, 10.0, 20.0])
def test_jaw_angle_and_lower_incisor_follow_the_applied_rotation(face, deg):
    posed = face.pose({"jaw_deg": deg})
    assert m.jaw_deg(face, posed) == pytest.approx(deg, abs=1e-9)
    pivot = 0.5 * (face.landmarks["condyle_l"] + face.landmarks["condyle_r"])
    lower = rotate_x(face.landmarks["lower_incisor_edge"], pivot, deg)
    assert np.allclose(m.lower_incisor_edge(face, posed), lower, atol=1e-9)
    assert m.incisor_gap_mm(face, posed) == pytest.approx(
        face.landmarks["upper_incisor_edge"][1] - lower[1]
    )
    assert m.lip_aperture_mm(face, posed) > 0.0


def test_rounding_protrudes_and_narrows(face):
    rounded = face.pose({"orbicularis_oris": 1.0})
    rest = face.pose({})
    assert m.lip_protrusion_mm(face, rounded) > 2.0
    assert m.lip_width_mm(face, rounded) < m.lip_width_mm(face, rest)
    # Protrusion is the mean z displacement of the two lip midpoints, by hand:
    idx = [int(face.landmarks[k]) for k in ("upper_lip_outer_index", "lower_lip_outer_index")]
    dz = rounded["skin"][idx, 2] - face.parts["skin"].vertices[idx, 2]
    assert m.lip_protrusion_mm(face, rounded) == pytest.approx(dz.mean())


def test_lip_to_incisor_and_tongue_tip_at_rest(face):
    rest = face.pose({})
    lower_lip = face.parts["skin"].vertices[face.landmarks["lower_lip_region_index"]]
    teeth = face.parts["teeth_upper"]
    # The distance to the teeth's surface is at most the distance to its nearest vertex, and
    # at least that less the longest edge of a tooth triangle.
    nearest_vertex = np.linalg.norm(lower_lip[:, None] - teeth.vertices[None], axis=2).min()
    tri = teeth.vertices[teeth.faces]
    longest = np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2).max()
    d = m.lip_to_incisor_mm(face, rest)
    assert nearest_vertex - longest <= d <= nearest_vertex + 1e-9 and d > 0
    assert m.tongue_tip_mm(face, rest) < 0  # the tongue lies behind the teeth


def test_segment_at_covers_every_time():
    from visemes.parse import segments_from_input

    segs = segments_from_input("a/b/a")
    assert m.segment_at(segs, 0.0).symbol == "sil"
    assert m.segment_at(segs, segs[2].start).symbol == "B"
    assert m.segment_at(segs, segs[-1].end).symbol == "sil"
