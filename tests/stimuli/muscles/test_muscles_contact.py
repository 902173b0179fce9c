"""LipContact: hand-computed gaps, symmetric resolution, closure, spread weights."""

import math

import numpy as np
import pytest

from stimuli.muscles import LipContact, MuscleError, falloff_spread


def test_penetration_resolved_to_midpoint():
    # upper at y = -1, lower at y = +1: gap = -1 - 1 = -2 < 0 -> both to the midpoint y = 0
    p = np.array([[3.0, -1.0, 2.0], [3.0, 1.0, 2.5]])
    c = LipContact([0], [1])
    np.testing.assert_allclose(c.gaps(p), [-2.0])
    out = c.apply(p)
    np.testing.assert_allclose(out, [[3, 0, 2], [3, 0, 2.5]], atol=1e-12)  # only y changes


def test_open_pairs_untouched_without_closure():
    p = np.array([[0.0, 2.0, 0.0], [0.0, -2.0, 0.0]])
    assert np.array_equal(LipContact([0], [1]).apply(p), p)


def test_closure_half_and_full():
    # gap 4; closure 0.5 -> gap 2: upper 2 -> 1, lower -2 -> -1; closure 1 -> both at 0
    p = np.array([[0.0, 2.0, 0.0], [0.0, -2.0, 0.0]])
    c = LipContact([0], [1])
    np.testing.assert_allclose(c.apply(p, 0.5)[:, 1], [1.0, -1.0], atol=1e-12)
    np.testing.assert_allclose(c.apply(p, 1.0)[:, 1], [0.0, 0.0], atol=1e-12)


def test_tilted_up_axis():
    # up = (0, 1, 1)/sqrt 2; upper (0,0,0), lower (0,1,1): gap = -(1+1)/sqrt2 = -1.4142135624;
    # each moves 0.7071067812 along up: upper -> (0, .5, .5), lower -> (0, .5, .5)
    p = np.array([[0.0, 0.0, 0.0], [0.0, 1.0, 1.0]])
    c = LipContact([0], [1], up=(0, 2, 2))
    np.testing.assert_allclose(c.gaps(p), [-math.sqrt(2)], atol=1e-12)
    np.testing.assert_allclose(c.apply(p), [[0, 0.5, 0.5], [0, 0.5, 0.5]], atol=1e-12)


def test_spread_moves_neighbours_by_their_weight():
    # nodes: 0 upper contour, 1 lower contour, 2 upper-lip neighbour (weight 0.5 on pair 0),
    # 3 lower-lip neighbour (weight 0.25). gap = 4, closure 1: half-correction = -2
    # -> node 2 moves 0.5*(-2) = -1 along up, node 3 moves -0.25*(-2) = +0.5
    p = np.array([[0, 2.0, 0], [0, -2.0, 0], [0, 5.0, 0], [0, -5.0, 0]])
    wu = np.array([[1.0], [0.0], [0.5], [0.0]])  # row 0 (a contour node) is ignored
    wl = np.array([[0.0], [1.0], [0.0], [0.25]])
    out = LipContact([0], [1], spread=(wu, wl)).apply(p, 1.0)
    np.testing.assert_allclose(out[:, 1], [0.0, 0.0, 4.0, -4.5], atol=1e-12)


def test_never_penetrates_and_full_closure_touches():
    rng = np.random.default_rng(3)
    n = 40
    upper = np.arange(n)
    lower = np.arange(n, 2 * n)
    p = rng.normal(size=(2 * n, 3)) * 3
    c = LipContact(upper, lower)
    assert np.all(c.gaps(c.apply(p)) >= -1e-12)
    np.testing.assert_allclose(c.gaps(c.apply(p, 1.0)), 0.0, atol=1e-12)
    q = c.apply(p)
    np.testing.assert_allclose(c.apply(q), q, atol=1e-12)  # idempotent


def test_falloff_spread_weights():
    # contour node 0 at the origin; region nodes at 0, 2.5, 5 and 20 mm; radius 10, cosine ramp:
    # weights cos(0.25*pi/2) = 0.9238795325, cos(0.5*pi/2) = 0.7071067812, 0 (outside)
    pts = np.array([[0, 0, 0], [2.5, 0, 0], [0, 5, 0], [20, 0, 0.0]])
    w = falloff_spread(pts, [0], [1, 2, 3], 10.0).toarray()
    np.testing.assert_allclose(w[:, 0], [0, 0.9238795325, 0.7071067812, 0], atol=1e-9)


def test_contact_errors():
    with pytest.raises(MuscleError, match="same number"):
        LipContact([0, 1], [2])
    with pytest.raises(MuscleError, match="disjoint"):
        LipContact([0, 1], [1, 2])
    with pytest.raises(MuscleError, match="at most once"):
        LipContact([0, 0], [1, 2])
    with pytest.raises(MuscleError, match=r"up.*non-zero"):
        LipContact([0], [1], up=(0, 0, 0))
    with pytest.raises(MuscleError, match=r"closure.*\[0, 1\]"):
        LipContact([0], [1]).apply(np.zeros((2, 3)), 1.5)
    with pytest.raises(MuscleError, match="rows"):
        LipContact([0], [5]).apply(np.zeros((2, 3)))
    with pytest.raises(MuscleError, match=r"Wu.*\[0, 1\]"):
        LipContact([0], [1], spread=(np.full((2, 1), 2.0), np.zeros((2, 1))))
