"""Hand-computed values for the linear muscle, both methods (docs/muscle-model.md).

Rig used throughout unless stated: V1 = (0, 0, 0), V2 = (10, 0, 0) (the axis is +x),
Omega = 35 deg, Rs = 7 mm, Rf = 14 mm, K = 0.75, E = 1 (the paper's Figure 6 constants).
"""

import math

import numpy as np
import pytest

from stimuli.muscles import LinearMuscle

V1 = (0.0, 0.0, 0.0)
V2 = (10.0, 0.0, 0.0)


def fig6(**kw):
    args = dict(zone=35.0, fall_start=7.0, fall_finish=14.0, spring=0.75)
    args.update(kw)
    return LinearMuscle(V1, V2, **args)


def moved(muscle, p, a=1.0, method="waters1987"):
    return muscle.displace(np.array([p], dtype=float), a, method=method)[0]


# ---- waters1987 ------------------------------------------------------------------------------


def test_inside_rs_on_axis():
    # D=5 <= Rs=7: R = cos((1-5/7)*pi/2) = cos(pi/7) = 0.9009688679; A = cos(0) = 1
    # move = K*A*R*D = 0.75*0.9009688679*5 = 3.3786332546 toward V1 -> x' = 1.6213667454
    np.testing.assert_allclose(moved(fig6(), (5, 0, 0)), (1.6213667454, 0, 0), atol=1e-9)


def test_inside_rs_half_way():
    # D=3.5: R = cos((1-0.5)*pi/2) = cos(pi/4) = 0.7071067812
    # move = 0.75*0.7071067812*3.5 = 1.8561553006 -> x' = 1.6438446994
    np.testing.assert_allclose(moved(fig6(), (3.5, 0, 0)), (1.6438446994, 0, 0), atol=1e-9)


def test_exactly_at_rs():
    # D=Rs=7: both branches give R = cos(0) = 1; move = 0.75*7 = 5.25 -> x' = 1.75
    np.testing.assert_allclose(moved(fig6(), (7, 0, 0)), (1.75, 0, 0), atol=1e-12)


def test_between_rs_and_rf():
    # D=10: R = cos(((10-7)/7)*pi/2) = cos(3*pi/14) = 0.7818314825
    # move = 0.75*0.7818314825*10 = 5.8637361185 -> x' = 4.1362638815
    np.testing.assert_allclose(moved(fig6(), (10, 0, 0)), (4.1362638815, 0, 0), atol=1e-9)
    # D=12: R = cos((5/7)*pi/2) = 0.4338837391; move = 0.75*0.4338837391*12 = 3.9049536522
    np.testing.assert_allclose(moved(fig6(), (12, 0, 0)), (8.0950463478, 0, 0), atol=1e-9)


def test_at_rf_and_just_past():
    # D=Rf=14: R = cos(pi/2) = 0 (6e-17 in floating point) -> no visible move
    np.testing.assert_allclose(moved(fig6(), (14, 0, 0)), (14, 0, 0), atol=1e-12)
    # D > Rf: untouched, bit for bit
    p = np.array([14.000001, 0.0, 0.0])
    assert np.array_equal(moved(fig6(), p), p)


def test_zone_edge_and_just_inside():
    # mu = 34 deg (just inside Omega=35), D = Rs = 7: A = cos((34/35)*pi/2) = 0.0448648304, R = 1
    # point = 7*(cos 34, sin 34, 0) = (5.8032630079, 3.9143503243, 0)
    # move = 0.75*0.0448648304*7 = 0.2355403594 along -p/|p|
    p = 7.0 * np.array([math.cos(math.radians(34)), math.sin(math.radians(34)), 0.0])
    d = moved(fig6(), p) - p
    np.testing.assert_allclose(np.linalg.norm(d), 0.2355403594, atol=1e-9)
    np.testing.assert_allclose(d / np.linalg.norm(d), -p / 7.0, atol=1e-12)
    # mu = 35 deg exactly: A = cos(pi/2) = 0 -> no move (to rounding)
    p = 7.0 * np.array([math.cos(math.radians(35)), 0.0, math.sin(math.radians(35))])
    np.testing.assert_allclose(moved(fig6(), p), p, atol=1e-12)
    # mu = 36 deg: outside, untouched bit for bit
    p = 7.0 * np.array([math.cos(math.radians(36)), math.sin(math.radians(36)), 0.0])
    assert np.array_equal(moved(fig6(), p), p)


def test_off_axis_half_zone():
    # mu = 17.5 deg = Omega/2, D = 7: A = cos(pi/4) = 0.7071067812, R = 1
    # |move| = 0.75*0.7071067812*7 = 3.7123106012
    p = 7.0 * np.array([math.cos(math.radians(17.5)), 0.0, math.sin(math.radians(17.5))])
    d = moved(fig6(), p) - p
    np.testing.assert_allclose(np.linalg.norm(d), 3.7123106012, atol=1e-9)


def test_behind_attachment_and_sideways():
    m = fig6()
    for p in [(-5.0, 0.0, 0.0), (0.0, 5.0, 0.0), (0.0, 0.0, -3.0)]:  # mu = 180, 90, 90 deg
        assert np.array_equal(moved(m, p), np.array(p))


def test_at_the_attachment_itself():
    # D = 0: no move (the direction to V1 is undefined)
    assert np.array_equal(moved(fig6(), V1), np.zeros(3))


def test_elasticity_ten():
    # E=10, D=5 on the axis: (A*R)^E = 0.9009688679^10 = 0.3524502688
    # move = 0.75*0.3524502688*5 = 1.3216885082 -> x' = 3.6783114918
    np.testing.assert_allclose(
        moved(fig6(elasticity=10.0), (5, 0, 0)), (3.6783114918, 0, 0), atol=1e-9
    )


def test_negative_activation_pushes_away():
    # a = -0.5 at D = Rs = 7: p' = 7 + (-0.5)*0.75*1*1*(0 - 7) = 7 + 2.625 = 9.625
    np.testing.assert_allclose(moved(fig6(), (7, 0, 0), a=-0.5), (9.625, 0, 0), atol=1e-12)


def test_activation_scales_linearly_and_zero_is_identity():
    m = fig6()
    p = np.array([[10.0, 1.0, 0.5], [5.0, -2.0, 1.0]])
    d1 = m.displace(p, 1.0) - p
    np.testing.assert_allclose(m.displace(p, 0.3) - p, 0.3 * d1, atol=1e-12)
    np.testing.assert_allclose(m.field(p), d1, atol=1e-12)
    assert np.array_equal(m.displace(p, 0.0), p)


def test_linear_interpolant():
    # "linear" ramp f(x) = 1 - x; D=5 <= Rs: R = 1 - (1 - 5/7) = 5/7 = 0.7142857143
    # move = 0.75*(5/7)*5 = 2.6785714286 -> x' = 2.3214285714
    m = fig6(interpolant="linear")
    np.testing.assert_allclose(moved(m, (5, 0, 0)), (2.3214285714, 0, 0), atol=1e-9)


def test_attachment_not_at_origin_and_tilted_axis():
    # same muscle translated by (1, 2, 3) and pointing along +y: D=10 on the axis -> move 5.8637361185
    m = LinearMuscle((1, 2, 3), (1, 50, 3), 35, 7, 14, 0.75)
    np.testing.assert_allclose(moved(m, (1, 12, 3)), (1, 2 + 4.1362638815, 3), atol=1e-9)


# ---- parke-waters-1996 -----------------------------------------------------------------------

BOOK = "parke-waters-1996"


def test_book_on_axis_between_rs_and_rf():
    # A = 1 - cos(0)/cos(35 deg) = 1 - 1/0.8191520443 = -0.2207745888
    # D=10: R = cos((3/7)*pi/2) = 0.7818314825
    # p' = p + A*R*(p - V1) = 10 - 0.2207745888*0.7818314825*10 = 8.2739147598
    np.testing.assert_allclose(
        moved(fig6(), (10, 0, 0), method=BOOK), (8.2739147598, 0, 0), atol=1e-9
    )


def test_book_inside_rs_and_at_rs():
    # D=5 < Rs: R = 1 -> p' = 5 - 0.2207745888*5 = 3.8961270562
    np.testing.assert_allclose(
        moved(fig6(), (5, 0, 0), method=BOOK), (3.8961270562, 0, 0), atol=1e-9
    )
    # D=Rs=7 (inclusive second branch): R = cos(0) = 1 -> p' = 7 - 0.2207745888*7 = 5.4545778784
    np.testing.assert_allclose(
        moved(fig6(), (7, 0, 0), method=BOOK), (5.4545778784, 0, 0), atol=1e-9
    )


def test_book_off_axis():
    # mu = 20 deg, D = 5: A = 1 - cos 20/cos 35 = 1 - 0.9396926208/0.8191520443 = -0.1471528727
    # |move| = 0.1471528727 * 5 = 0.7357643635, toward V1
    p = 5.0 * np.array([math.cos(math.radians(20)), math.sin(math.radians(20)), 0.0])
    d = moved(fig6(), p, method=BOOK) - p
    np.testing.assert_allclose(np.linalg.norm(d), 0.7357643635, atol=1e-9)
    np.testing.assert_allclose(d / np.linalg.norm(d), -p / 5.0, atol=1e-12)


def test_book_overshoots_for_a_wide_zone():
    # Omega = 80 deg: A = 1 - 1/cos 80 = 1 - 1/0.1736481777 = -4.7587704831 on the axis
    # D=5 < Rs: p' = 5 - 4.7587704831*5 = -18.7938524157: past V1 (x < 0) and a move of
    # 23.79 mm for a node 5 mm from the attachment. waters1987 with the same constants
    # moves it 0.75*cos(pi/7)*5 = 3.38 mm and never past V1.
    m = fig6(zone=80.0)
    p_book = moved(m, (5, 0, 0), method=BOOK)
    np.testing.assert_allclose(p_book, (-18.7938524157, 0, 0), atol=1e-9)
    assert p_book[0] < 0.0 and abs(p_book[0] - 5.0) > 5.0
    p_w = moved(m, (5, 0, 0))
    assert 0.0 < p_w[0] < 5.0


def test_book_ignores_spring_and_elasticity():
    p = np.array([[10.0, 1.0, 0.0], [4.0, -1.0, 1.0]])
    a = fig6(spring=0.1, elasticity=1.0).field(p, method=BOOK)
    b = fig6(spring=0.9, elasticity=7.0).field(p, method=BOOK)
    assert np.array_equal(a, b)


def test_book_edges_inclusive_and_outside():
    m = fig6()
    # D = Rf: R = cos(pi/2) = 0; D > Rf, mu > Omega, D = 0: untouched
    np.testing.assert_allclose(moved(m, (14, 0, 0), method=BOOK), (14, 0, 0), atol=1e-12)
    for p in [(14.001, 0, 0), (-3, 0, 0), (0, 0, 0)]:
        assert np.array_equal(moved(m, p, method=BOOK), np.array(p, dtype=float))
    p = 7.0 * np.array([math.cos(math.radians(35)), math.sin(math.radians(35)), 0.0])
    np.testing.assert_allclose(moved(m, p, method=BOOK), p, atol=1e-12)  # A = 0 on the edge


def test_waters_is_the_default_method():
    p = np.array([[10.0, 0.0, 0.0]])
    m = fig6()
    assert np.array_equal(m.displace(p, 1.0), m.displace(p, 1.0, method="waters1987"))
    assert not np.allclose(m.displace(p, 1.0), m.displace(p, 1.0, method=BOOK))


@pytest.mark.parametrize("method", ["waters1987", BOOK])
def test_output_is_new_float64_array(method):
    p = np.array([[10, 0, 0], [30, 0, 0]], dtype=np.int32)
    out = fig6().displace(p, 1.0, method=method)
    assert out.dtype == np.float64 and out.shape == (2, 3)
    assert p[0, 0] == 10  # input untouched
