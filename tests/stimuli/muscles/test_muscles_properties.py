"""Property tests (hypothesis): continuity, no passing the attachment, zero outside the zone,
mirror symmetry, the mobility bound, and exactness of the sequential mode's pruning."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from stimuli.muscles import RAMPS, LinearMuscle, MuscleModel, SphincterMuscle
from stimuli.muscles.mobility import smooth_clamp

FAST = settings(max_examples=40, deadline=None)
SLOPE = math.pi / 2  # the steepest slope of any built-in ramp on [0, 1]

coord = st.floats(-20, 20)
vec3 = st.tuples(coord, coord, coord)
unit = (
    st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1))
    .map(np.array)
    .filter(lambda v: np.linalg.norm(v) > 0.2)
    .map(lambda v: v / np.linalg.norm(v))
)


@st.composite
def muscles(draw):
    v1 = np.array(draw(vec3))
    axis = draw(unit)
    rs = draw(st.floats(1, 20))
    return LinearMuscle(
        v1,
        v1 + draw(st.floats(3, 30)) * axis,
        zone=draw(st.floats(5, 85)),
        fall_start=rs,
        fall_finish=rs + draw(st.floats(1, 30)),
        spring=draw(st.floats(0.05, 0.95)),
        elasticity=draw(st.floats(1, 10)),
        interpolant=draw(st.sampled_from(sorted(RAMPS))),
    )


def perpendicular(axis, other):
    p = np.cross(axis, other)
    if np.linalg.norm(p) < 1e-3:
        p = np.cross(axis, [0.3, -0.7, 0.64])
    return p / np.linalg.norm(p)


def at(m, dist, mu_rad, side):
    """Point at distance ``dist`` from V1 at angle ``mu_rad`` from the axis, toward ``side``."""
    u = m.direction
    return m.attachment + dist * (math.cos(mu_rad) * u + math.sin(mu_rad) * side)


def field1(m, p, method="waters1987"):
    return m.field(np.atleast_2d(p), method=method)[0]


@FAST
@given(m=muscles(), frac=st.floats(0.01, 0.99), other=unit)
def test_continuous_across_zone_edge(m, frac, other):
    # inside, a hair from the edge: |f| <= K D * slope * (delta/Omega); just outside: exactly 0
    side = perpendicular(m.direction, other)
    om = math.radians(m.zone)
    dist = frac * m.fall_finish
    delta = 1e-7
    inner = np.linalg.norm(field1(m, at(m, dist, om - delta, side)))
    assert inner <= m.spring * dist * SLOPE * (delta / om) * 1.01 + 1e-12
    assert np.array_equal(field1(m, at(m, dist, om + 1e-6, side)), np.zeros(3))


@FAST
@given(m=muscles(), mu_frac=st.floats(0, 0.99), other=unit)
def test_continuous_across_rs_and_rf(m, mu_frac, other):
    side = perpendicular(m.direction, other)
    mu = mu_frac * math.radians(m.zone)
    rs, rf, k, e = m.fall_start, m.fall_finish, m.spring, m.elasticity
    eps = 1e-7
    # |d(K (AR)^E D)/dD| <= K (1 + D E slope max(1/Rs, 1/(Rf-Rs))) along a ray
    lip = k * (1 + rf * e * SLOPE * max(1 / rs, 1 / (rf - rs)))
    jump = np.linalg.norm(
        field1(m, at(m, rs + eps, mu, side)) - field1(m, at(m, rs - eps, mu, side))
    )
    assert jump <= lip * 2 * eps * 1.01 + 1e-12
    # at Rf the field goes to 0: |f(Rf - eps)| <= K Rf slope eps / (Rf - Rs); past Rf exactly 0
    near = np.linalg.norm(field1(m, at(m, rf - eps, mu, side)))
    assert near <= k * rf * SLOPE * eps / (rf - rs) * 1.01 + 1e-12
    assert np.array_equal(field1(m, at(m, rf * (1 + 1e-6), mu, side)), np.zeros(3))


@FAST
@given(
    m=muscles(),
    pts=st.lists(vec3, min_size=1, max_size=30),
    a=st.floats(-1, 1),
)
def test_never_passes_the_attachment(m, pts, a):
    # p' - V1 = s (p - V1) with s in [1 - K, 1] for a >= 0 and [1, 1 + K] for a <= 0
    p = np.array(pts) * 2.0
    q = m.displace(p, a)
    d0 = p - m.attachment
    d1 = q - m.attachment
    n2 = np.einsum("ij,ij->i", d0, d0)
    ok = n2 > 1e-12
    s = np.einsum("ij,ij->i", d0, d1)[ok] / n2[ok]
    assert np.all(s >= 1 - m.spring - 1e-12) and np.all(s <= 1 + m.spring + 1e-12)
    if a >= 0:
        assert np.all(s <= 1 + 1e-12)
    np.testing.assert_allclose(np.cross(d0, d1), 0.0, atol=1e-9 * (1 + np.abs(d0).max()))


@FAST
@given(
    m=muscles(),
    other=unit,
    mu_frac=st.floats(1.0001, 3.0),
    dist_frac=st.floats(0.01, 3.0),
)
def test_outside_the_zone_never_moves(m, other, mu_frac, dist_frac):
    side = perpendicular(m.direction, other)
    om = math.radians(m.zone)
    mu = min(mu_frac * om, math.pi)
    outside_angle = at(m, dist_frac * m.fall_finish, mu, side)
    beyond_rf = at(m, (1.0001 + dist_frac) * m.fall_finish, 0.5 * om, side)
    for method in ("waters1987", "parke-waters-1996"):
        f = m.field(np.array([outside_angle, beyond_rf]), method=method)
        assert np.array_equal(f, np.zeros((2, 3)))


MIRROR = np.diag([-1.0, 1.0, 1.0])


@FAST
@given(m=muscles(), pts=st.lists(vec3, min_size=1, max_size=30))
def test_mirrored_muscle_gives_mirrored_field(m, pts):
    mm = LinearMuscle(
        MIRROR @ m.attachment,
        MIRROR @ m.insertion,
        m.zone,
        m.fall_start,
        m.fall_finish,
        m.spring,
        m.elasticity,
        m.interpolant,
    )
    p = np.array(pts)
    for method in ("waters1987", "parke-waters-1996"):
        np.testing.assert_allclose(
            mm.field(p @ MIRROR, method=method), m.field(p, method=method) @ MIRROR, atol=1e-9
        )


def rotation(q):
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q)
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


quat = st.tuples(*[st.floats(-1, 1)] * 4).filter(lambda q: np.linalg.norm(q) > 0.2)


@FAST
@given(
    c=vec3,
    q=quat,
    lx=st.floats(2, 30),
    ly=st.floats(2, 30),
    t=st.floats(0.05, 0.95),
    e=st.floats(1, 5),
    pr=st.floats(-5, 5),
    pts=st.lists(vec3, min_size=1, max_size=30),
)
def test_mirrored_sphincter_gives_mirrored_field(c, q, lx, ly, t, e, pr, pts):
    axes = rotation(q)
    s = SphincterMuscle(c, (lx, ly), t, e, pr, axes)
    # mirrored frame: rows (-S x, S y, S z) stay right-handed
    maxes = np.vstack([-(MIRROR @ axes[0]), MIRROR @ axes[1], MIRROR @ axes[2]])
    sm = SphincterMuscle(MIRROR @ np.array(c), (lx, ly), t, e, pr, maxes)
    p = np.array(pts) + np.array(c)
    np.testing.assert_allclose(sm.field(p @ MIRROR), s.field(p) @ MIRROR, atol=1e-9)


@st.composite
def rigs(draw):
    n_lin = draw(st.integers(1, 5))
    mus = {}
    for i in range(n_lin):
        v1 = np.array(draw(st.tuples(*[st.floats(-5, 5)] * 3)))
        mus[f"lin{i}"] = LinearMuscle(
            v1,
            v1 + 10 * draw(unit),
            draw(st.floats(20, 80)),
            draw(st.floats(3, 8)),
            draw(st.floats(10, 20)),
            draw(st.floats(0.3, 0.95)),
            draw(st.floats(1, 3)),
        )
    if draw(st.booleans()):
        mus["oo"] = SphincterMuscle(
            (0, 0, 0),
            (draw(st.floats(5, 15)), draw(st.floats(3, 10))),
            draw(st.floats(0.2, 0.9)),
            protrusion=draw(st.floats(-4, 4)),
        )
    return mus


@settings(max_examples=30, deadline=None)
@given(
    mus=rigs(),
    seed=st.integers(0, 2**32 - 1),
    ceiling=st.floats(0.5, 30),
    mode=st.sampled_from(["summed", "sequential"]),
    method=st.sampled_from(["waters1987", "parke-waters-1996"]),
)
def test_displacement_bound_always_holds(mus, seed, ceiling, mode, method):
    rng = np.random.default_rng(seed)
    rest = rng.uniform(-15, 15, size=(150, 3))
    model = MuscleModel(rest, mus, mode=mode, method=method, bound_ceiling=ceiling)
    assert np.all(model.bound <= ceiling)
    for _ in range(3):
        acts = {k: float(rng.uniform(-1, 1)) for k in mus}
        mag = np.linalg.norm(model.deform(acts) - rest, axis=1)
        assert np.all(mag <= model.bound * (1 + 1e-12) + 1e-12)


@settings(max_examples=30, deadline=None)
@given(
    mus=rigs(),
    seed=st.integers(0, 2**32 - 1),
    method=st.sampled_from(["waters1987", "parke-waters-1996"]),
)
def test_sequential_pruning_is_exact(mus, seed, method):
    # brute force: every muscle on every node, in rig order, then the model's own clamp
    rng = np.random.default_rng(seed)
    rest = rng.uniform(-25, 25, size=(200, 3))
    model = MuscleModel(rest, mus, mode="sequential", method=method)
    acts = {k: float(rng.uniform(-1, 1)) for k in mus}
    pos = rest.copy()
    for k, m in mus.items():
        if isinstance(m, LinearMuscle):
            pos = m.displace(pos, acts[k], method=method)
        else:
            pos = m.displace(pos, acts[k])
    want = rest + smooth_clamp(pos - rest, model.bound)
    np.testing.assert_allclose(model.deform(acts), want, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(b=st.floats(0.01, 30), m=st.floats(0, 1e4))
def test_smooth_clamp_is_bounded_monotone_and_identity_below_knee(b, m):
    d = np.array([[m, 0.0, 0.0], [m * 1.001 + 1e-9, 0.0, 0.0]])
    out = smooth_clamp(d, np.array([b, b]))[:, 0]
    assert out[0] <= b * (1 + 1e-12)
    assert out[1] >= out[0] * (1 - 1e-12)  # monotone up to rounding at saturation
    if m <= b / 1.5:
        assert out[0] == m
