"""Hand-computed values for the sphincter muscle (docs/muscle-model.md).

Rig unless stated: C = 0, (Lx, Ly) = (20, 10) mm, T = 0.5, E = 1, P = 3 mm, world axes.
"""

import numpy as np

from stimuli.muscles import SphincterMuscle


def mouth(**kw):
    args = dict(center=(0, 0, 0), semi_axes=(20, 10), tension=0.5, protrusion=3.0)
    args.update(kw)
    return SphincterMuscle(**args)


def move(m, p, a=1.0):
    p = np.array([p], dtype=float)
    return m.displace(p, a)[0] - p[0]


def test_inside_on_x_axis():
    # (10, 0, 5): r = sqrt((10/20)^2) = 0.5, R = cos(pi/4) = 0.7071067812
    # in plane: -0.5*0.7071067812*(10, 0) = (-3.5355339059, 0); along z: 3*0.7071067812 = 2.1213203436
    np.testing.assert_allclose(
        move(mouth(), (10, 0, 5)), (-3.5355339059, 0, 2.1213203436), atol=1e-9
    )


def test_inside_on_y_axis():
    # (0, 5, 0): r = 5/10 = 0.5, R = 0.7071067812; -0.5*0.7071067812*5 = -1.7677669530
    np.testing.assert_allclose(
        move(mouth(), (0, 5, 0)), (0, -1.7677669530, 2.1213203436), atol=1e-9
    )


def test_centre_only_protrudes():
    # r = 0: R = 1; (x, y) = 0 so the in-plane pull is 0; z move = P = 3
    np.testing.assert_allclose(move(mouth(), (0, 0, 0)), (0, 0, 3), atol=1e-12)


def test_edge_and_outside():
    m = mouth()
    for p in [(20, 0, 0), (0, 10, 0), (0, -10, 4), (0, 11, 0), (15, 8, 0)]:
        # r = 1, 1, 1, 1.1, sqrt(0.5625 + 0.64) = 1.0966: no move at all
        assert np.array_equal(move(m, p), np.zeros(3))


def test_elasticity_two():
    # E = 2, (10, 0, 0): R = cos(pi/4)^2 = 0.5 -> (-0.5*0.5*10, 0, 3*0.5) = (-2.5, 0, 1.5)
    np.testing.assert_allclose(move(mouth(elasticity=2.0), (10, 0, 0)), (-2.5, 0, 1.5), atol=1e-12)


def test_circular():
    # Lx = Ly = 10, (3, 4, 0): r = 5/10 = 0.5, R = 0.7071067812
    # -0.5*0.7071067812*(3, 4) = (-1.0606601718, -1.4142135624); no protrusion
    m = mouth(semi_axes=(10, 10), protrusion=0.0)
    np.testing.assert_allclose(move(m, (3, 4, 0)), (-1.0606601718, -1.4142135624, 0), atol=1e-9)


def test_negative_activation_relaxes_outward():
    # a = -1 at (10, 0, 0): +3.5355339059 in x, -2.1213203436 in z
    np.testing.assert_allclose(
        move(mouth(), (10, 0, 0), a=-1.0), (3.5355339059, 0, -2.1213203436), atol=1e-9
    )


def test_local_axes():
    # rows: local x = world y, local y = world z, local z = world x (det = +1).
    # world (5, 10, 0) -> local (10, 0, 5): local move (-3.5355339059, 0, 2.1213203436)
    # back to world: -3.5355*(0,1,0) + 2.1213*(1,0,0) = (2.1213203436, -3.5355339059, 0)
    axes = [[0, 1, 0], [0, 0, 1], [1, 0, 0]]
    np.testing.assert_allclose(
        move(mouth(axes=axes), (5, 10, 0)), (2.1213203436, -3.5355339059, 0), atol=1e-9
    )


def test_centre_offset():
    # C = (1, 2, 3): the node (11, 2, 8) has local offset (10, 0, 5) -> same move as above
    m = mouth(center=(1, 2, 3))
    np.testing.assert_allclose(move(m, (11, 2, 8)), (-3.5355339059, 0, 2.1213203436), atol=1e-9)


def test_depth_extension():
    # depth = 10, (10, 0, 5): extra factor cos((5/10)*pi/2) = 0.7071067812 -> R = 0.5
    # move = (-0.5*0.5*10, 0, 3*0.5) = (-2.5, 0, 1.5); |z| >= depth: no move
    m = mouth(depth=10.0)
    np.testing.assert_allclose(move(m, (10, 0, 5)), (-2.5, 0, 1.5), atol=1e-12)
    assert np.array_equal(move(m, (10, 0, 10)), np.zeros(3))
    assert np.array_equal(move(m, (0, 0, -40)), np.zeros(3))
    # without depth the paper's cylinder reaches any z
    np.testing.assert_allclose(move(mouth(), (0, 0, -40)), (0, 0, 3), atol=1e-12)


def test_field_is_displacement_at_one():
    m = mouth()
    p = np.array([[10.0, 0.0, 5.0], [0.0, 5.0, 0.0], [30.0, 0.0, 0.0]])
    np.testing.assert_allclose(m.field(p), m.displace(p, 1.0) - p, atol=1e-12)
    np.testing.assert_allclose(m.displace(p, 0.4) - p, 0.4 * m.field(p), atol=1e-12)
