"""Eyelid, Eyeball and Pupil: hand-computed rigid motions."""

import math

import numpy as np
import pytest

from stimuli.muscles import Eyeball, Eyelid, MuscleError, Pupil


def test_eyelid_closes_with_positive_angle():
    # eyeball centre (0, 0, 0), axis +x. A lid node 12 mm in front and slightly above, (0, 2, 12),
    # at w = 1 turned 30 deg: y' = 2 cos30 - 12 sin30 = 1.7320508 - 6 = -4.2679492,
    # z' = 2 sin30 + 12 cos30 = 1 + 10.3923048 = 11.3923048 (moved down over the eye, same radius)
    lid = Eyelid((0, 0, 0), (1, 0, 0), [1.0, 0.5, 0.0])
    p = np.array([[0, 2.0, 12.0], [0, 2.0, 12.0], [0, 2.0, 12.0]])
    out = lid.rotate(p, 30.0)
    np.testing.assert_allclose(out[0], [0, -4.2679492, 11.3923048], atol=1e-6)
    # w = 0.5 -> 15 deg: y' = 2 cos15 - 12 sin15 = 1.9318517 - 3.1058285 = -1.1739768
    np.testing.assert_allclose(
        out[1],
        [0, -1.1739768, 2 * math.sin(math.radians(15)) + 12 * math.cos(math.radians(15))],
        atol=1e-6,
    )
    assert np.array_equal(out[2], p[2])
    np.testing.assert_allclose(np.linalg.norm(out, axis=1), np.linalg.norm(p, axis=1))


def test_gaze_directions():
    np.testing.assert_allclose(Eyeball.gaze(0, 0), [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(Eyeball.gaze(90, 0), [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(Eyeball.gaze(0, 90), [0, 1, 0], atol=1e-12)
    # yaw 30, pitch 20: (cos20 sin30, sin20, cos20 cos30) = (0.4698463, 0.3420201, 0.8137977)
    np.testing.assert_allclose(Eyeball.gaze(30, 20), [0.4698463, 0.3420201, 0.8137977], atol=1e-6)


def test_eyeball_turn_moves_only_its_nodes():
    # centre (30, 40, 50); node 0 the pupil 12 mm in front; yaw 90 -> 12 mm toward +x
    p = np.array([[30, 40, 62.0], [30, 52, 50.0], [0, 0, 0.0]])
    eye = Eyeball((30, 40, 50), [0, 1])
    out = eye.turn(p, 90.0, 0.0)
    np.testing.assert_allclose(out[0], [42, 40, 50], atol=1e-12)
    np.testing.assert_allclose(out[1], [30, 52, 50], atol=1e-12)  # on the yaw axis
    assert np.array_equal(out[2], p[2])
    # pitch up 90: the front node goes to the top
    np.testing.assert_allclose(eye.turn(p, 0.0, 90.0)[0], [30, 52, 50], atol=1e-12)


def test_pupil_dilates_in_plane():
    # rim of radius 2 mm about (0, 0, 12), iris plane normal +z, nodes slightly off-plane (z 12.1)
    th = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    rim = np.c_[2 * np.cos(th), 2 * np.sin(th), np.full(8, 12.1)]
    pts = np.vstack([rim, [[0, 0, 0.0]]])
    pupil = Pupil((0, 0, 12), (0, 0, 1), np.arange(8))
    assert pupil.radius(pts) == pytest.approx(2.0)
    out = pupil.dilate(pts, 2.0)
    assert pupil.radius(out) == pytest.approx(4.0)  # 2 mm -> 4 mm
    np.testing.assert_allclose(out[:8, 2], 12.1)  # the normal component is kept
    np.testing.assert_allclose(out[:8, :2], 2 * rim[:, :2])
    assert np.array_equal(out[8], pts[8])


def test_eye_errors():
    with pytest.raises(MuscleError, match=r"scale.*\(0, 4\]"):
        Pupil((0, 0, 0), (0, 0, 1), [0]).dilate(np.zeros((1, 3)), 0.0)
    with pytest.raises(MuscleError, match=r"yaw_deg.*\[-90, 90\]"):
        Eyeball((0, 0, 0), [0]).turn(np.zeros((1, 3)), 100.0, 0.0)
    with pytest.raises(MuscleError, match=r"Eyelid: axis.*non-zero"):
        Eyelid((0, 0, 0), (0, 0, 0), [1.0])
    with pytest.raises(MuscleError, match="node_indices"):
        Eyeball((0, 0, 0), [-1])
