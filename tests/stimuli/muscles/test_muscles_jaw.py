"""Hand-computed jaw rotations (docs/muscle-model.md)."""

import math

import numpy as np

from stimuli.muscles import Jaw


def test_ninety_about_x_moves_y_to_z():
    # right-hand rule about +x: y -> z
    jaw = Jaw((0, 0, 0), (1, 0, 0), [1.0])
    np.testing.assert_allclose(jaw.rotate([[0, 1, 0]], 90.0), [[0, 0, 1]], atol=1e-12)


def test_pivot_offset_and_unnormalised_axis():
    # pivot (0, 0, -10), axis (2, 0, 0) -> +x. The node (0, 0, 0) is v = (0, 0, 10) from the pivot;
    # 90 deg about +x: (0, 0, 1) -> (0, -1, 0), so v -> (0, -10, 0), world (0, -10, -10)
    jaw = Jaw((0, 0, -10), (2, 0, 0), [1.0])
    np.testing.assert_allclose(jaw.rotate([[0, 0, 0]], 90.0), [[0, -10, -10]], atol=1e-12)


def test_thirty_about_y():
    # about +y by 30 deg: (1, 0, 0) -> (cos 30, 0, -sin 30) = (0.8660254038, 0, -0.5)
    jaw = Jaw((0, 0, 0), (0, 1, 0), [1.0])
    np.testing.assert_allclose(jaw.rotate([[1, 0, 0]], 30.0), [[0.8660254038, 0, -0.5]], atol=1e-9)


def test_weighted_rotation_scales_the_angle():
    # w = 0.5, 90 deg -> rotated by 45 deg: (0, 1, 0) -> (0, cos 45, sin 45) = (0, 0.7071, 0.7071)
    # (a linear blend of rest and fully rotated would give (0, 0.5, 0.5), 0.7071 from the axis)
    # w = 0 stays; w = 1 rotates fully.
    jaw = Jaw((0, 0, 0), (1, 0, 0), [0.5, 0.0, 1.0])
    out = jaw.rotate([[0, 1, 0], [0, 1, 0], [0, 1, 0]], 90.0)
    c = math.cos(math.pi / 4)
    np.testing.assert_allclose(out, [[0, c, c], [0, 1, 0], [0, 0, 1]], atol=1e-12)
    assert np.array_equal(out[1], [0.0, 1.0, 0.0])


def test_full_weight_nodes_move_rigidly():
    rng = np.random.default_rng(0)
    p = rng.normal(size=(20, 3)) * 30
    jaw = Jaw((0, 10, -60), (1, 0.1, 0), np.ones(20))
    q = jaw.rotate(p, 23.0)
    dp = np.linalg.norm(p[:, None] - p[None], axis=-1)
    dq = np.linalg.norm(q[:, None] - q[None], axis=-1)
    np.testing.assert_allclose(dq, dp, atol=1e-9)


def test_positive_angle_opens_a_forward_facing_jaw():
    # condyle behind and above the chin; axis +x: the chin goes down (-y) and back (-z)
    jaw = Jaw((0, 0, 0), (1, 0, 0), [1.0])
    chin = np.array([[0.0, -80.0, 80.0]])
    q = jaw.rotate(chin, 10.0)[0]
    assert q[1] < -80.0 and q[2] < 80.0
    # 10 deg, cos 10 = 0.9848077530, sin 10 = 0.1736481777:
    # y' = y cos - z sin = -78.7846202 - 13.8918542 = -92.6764745
    # z' = y sin + z cos = -13.8918542 + 78.7846202 = 64.8927660
    np.testing.assert_allclose(q, [0, -92.6764745, 64.8927660], atol=1e-6)


def test_zero_angle_is_identity_and_copies():
    p = np.array([[1.0, 2.0, 3.0]])
    out = Jaw((0, 0, 0), (1, 0, 0), [1.0]).rotate(p, 0.0)
    assert np.array_equal(out, p) and out is not p
