"""MuscleModel: summed vs sequential, the mobility clamp, jaw, rigid parts (docs/muscle-model.md)."""

import math

import numpy as np
import pytest

from stimuli.muscles import Jaw, LinearMuscle, MuscleError, MuscleModel, SphincterMuscle


def fig6(v1=(0, 0, 0), v2=(10, 0, 0)):
    return LinearMuscle(v1, v2, 35, 7, 14, 0.75)


def test_summed_overlap_hand_computed_with_clamp():
    # Two identical muscles on the node (7, 0, 0): each moves it 0.75*7 = 5.25 at a = 1.
    # reach = 5.25, bound = min(25, 1.5*5.25) = 7.875, knee = 7.875/1.5 = 5.25, soft = 2.625.
    # summed: |d| = 10.5 > knee -> 5.25 + 2.625*tanh((10.5-5.25)/2.625) = 5.25 + 2.625*tanh(2)
    #       = 5.25 + 2.625*0.9640275801 = 7.7805723977 -> x' = 7 - 7.7805723977 = -0.7805723977
    rest = np.array([[7.0, 0, 0]])
    m = MuscleModel(rest, {"a": fig6(), "b": fig6()})
    np.testing.assert_allclose(m.bound, [7.875])
    np.testing.assert_allclose(m.deform({"a": 1, "b": 1}), [[-0.7805723977, 0, 0]], atol=1e-9)


def test_sequential_overlap_hand_computed():
    # first muscle: 7 -> 1.75. second acts on D = 1.75: R = cos((1-1.75/7)*pi/2) = cos(3*pi/8)
    # = 0.3826834324, move = 0.75*0.3826834324*1.75 = 0.5022720050 -> |d| total = 5.7522720050
    # > knee 5.25: 5.25 + 2.625*tanh(0.5022720050/2.625) = 5.25 + 2.625*0.1890403 = 5.7462308
    # -> x' = 7 - 5.7462307918 = 1.2537692082
    rest = np.array([[7.0, 0, 0]])
    m = MuscleModel(rest, {"a": fig6(), "b": fig6()}, mode="sequential")
    np.testing.assert_allclose(m.deform({"a": 1, "b": 1}), [[1.2537692082, 0, 0]], atol=1e-9)


def test_summed_and_sequential_differ_where_muscles_overlap():
    rest = np.array([[7.0, 0, 0], [6.0, 1.0, 0.0]])
    mus = {"a": fig6(), "b": fig6((0, 0, 0), (10, 3, 0))}
    acts = {"a": 0.8, "b": 0.6}
    s = MuscleModel(rest, mus).deform(acts)
    q = MuscleModel(rest, mus, mode="sequential").deform(acts)
    assert np.all(np.linalg.norm(s - q, axis=1) > 1e-3)


def test_summed_and_sequential_agree_where_muscles_do_not_overlap():
    # two muscles 100 mm apart; each node is moved by one muscle only, so both modes give
    # exactly the single-muscle result (and the clamp is the identity up to one muscle's reach)
    g = np.stack(np.meshgrid(np.linspace(-2, 16, 10), np.linspace(-8, 8, 9)), -1).reshape(-1, 2)
    left = np.c_[g, np.zeros(len(g))]
    right = left + (100, 0, 0)
    rest = np.vstack([left, right])
    mus = {"l": fig6(), "r": fig6((100, 0, 0), (110, 0, 0))}
    acts = {"l": 1.0, "r": 0.7}
    s = MuscleModel(rest, mus).deform(acts)
    q = MuscleModel(rest, mus, mode="sequential").deform(acts)
    np.testing.assert_allclose(s, q, atol=1e-12)
    np.testing.assert_allclose(s[: len(left)], fig6().displace(left, 1.0), atol=1e-12)
    np.testing.assert_allclose(
        s[len(left) :], fig6((100, 0, 0), (110, 0, 0)).displace(right, 0.7), atol=1e-12
    )


def test_summed_is_order_independent_sequential_is_not():
    rest = np.array([[7.0, 0, 0], [6.0, 1.0, 0.0]])
    a, b = fig6(), fig6((0, 0, 0), (10, 3, 0))
    acts = {"a": 0.8, "b": 0.6}
    ab = MuscleModel(rest, {"a": a, "b": b}).deform(acts)
    ba = MuscleModel(rest, {"b": b, "a": a}).deform(acts)
    np.testing.assert_allclose(ab, ba, atol=1e-12)
    sab = MuscleModel(rest, {"a": a, "b": b}, mode="sequential").deform(acts)
    sba = MuscleModel(rest, {"b": b, "a": a}, mode="sequential").deform(acts)
    assert not np.allclose(sab, sba)


def test_bound_ceiling_caps_a_single_muscle():
    # ceiling 3: bound = min(3, 7.875) = 3, knee 2, soft 1; |d| = 5.25
    # -> 2 + tanh(3.25) = 2 + 0.9969976 = 2.9969976 (< 3) -> x' = 7 - 2.9969976 = 4.0030024
    m = MuscleModel(np.array([[7.0, 0, 0]]), {"a": fig6()}, bound_ceiling=3.0)
    out = m.deform({"a": 1.0})
    np.testing.assert_allclose(out, [[4.0030024, 0, 0]], atol=1e-6)
    assert 7.0 - out[0, 0] < 3.0


def test_clamp_never_exceeded_many_overlapping_muscles():
    rng = np.random.default_rng(1)
    rest = rng.uniform(-5, 15, size=(400, 3))
    mus = {f"m{i}": fig6((0, 0, 0), tuple(rng.normal(size=3) + (3, 0, 0))) for i in range(8)}
    for mode in ("summed", "sequential"):
        model = MuscleModel(rest, mus, mode=mode, bound_ceiling=4.0)
        for _ in range(5):
            acts = {k: float(rng.uniform(-1, 1)) for k in mus}
            mag = np.linalg.norm(model.deform(acts) - rest, axis=1)
            assert np.all(mag <= model.bound * (1 + 1e-12))
            assert np.all(model.bound <= 4.0)
    assert model.common_attractors.size > 0
    assert model.attractor_count.max() >= 2


def test_missing_names_are_zero_and_no_activation_is_rest():
    rest = np.array([[7.0, 0, 0]])
    m = MuscleModel(rest, {"a": fig6(), "b": fig6((0, 0, 0), (0, 10, 0))})
    assert m.names == ("a", "b")
    assert np.array_equal(m.deform({}), rest)
    np.testing.assert_allclose(m.deform({"a": 1.0}), [[1.75, 0, 0]], atol=1e-12)


def test_sphincter_in_model():
    # (10, 0, 5) under the sphincter of test_muscles_sphincter: move (-3.5355339059, 0, 2.1213203436)
    s = SphincterMuscle((0, 0, 0), (20, 10), 0.5, protrusion=3.0)
    m = MuscleModel(np.array([[10.0, 0, 5]]), {"oo": s})
    np.testing.assert_allclose(m.deform({"oo": 1}), [[6.4644660941, 0, 7.1213203436]], atol=1e-9)


def test_jaw_applied_after_muscles():
    # muscle moves (7,0,0) -> (1.75,0,0)... then a 90 deg jaw about +z through the origin, w = 1:
    # (1.75, 0, 0) -> (0, 1.75, 0)
    jaw = Jaw((0, 0, 0), (0, 0, 1), [1.0])
    m = MuscleModel(np.array([[7.0, 0, 0]]), {"a": fig6()}, jaw=jaw)
    np.testing.assert_allclose(m.deform({"a": 1.0}, jaw_deg=90.0), [[0, 1.75, 0]], atol=1e-12)
    np.testing.assert_allclose(m.deform({}, jaw_deg=90.0), [[0, 7, 0]], atol=1e-12)


def test_rigid_parts_ride_the_jaw_and_are_not_deformed():
    # node 0 skin (w = 0.5), node 1 a tooth inside the muscle's zone with jaw weight 0 given:
    # as a rigid part it gets w = 1 and no muscle displacement.
    rest = np.array([[7.0, 0, 0], [10.0, 0, 0]])
    jaw = Jaw((0, 0, 0), (0, 0, 1), [0.5, 0.0])
    m = MuscleModel(rest, {"a": fig6()}, jaw=jaw, rigid={"lower_teeth": [1]})
    out = m.deform({"a": 1.0}, jaw_deg=90.0)
    np.testing.assert_allclose(out[1], [0, 10, 0], atol=1e-12)  # 90 deg rigidly, no pull
    c = math.cos(math.pi / 4)
    np.testing.assert_allclose(out[0], [1.75 * c, 1.75 * c, 0], atol=1e-12)  # 45 deg
    assert m.jaw.weights.tolist() == [0.5, 1.0]
    assert m.rigid["lower_teeth"].tolist() == [1]


def test_static_parts_never_move():
    rest = np.array([[7.0, 0, 0], [10.0, 0, 0]])
    jaw = Jaw((0, 0, 0), (0, 0, 1), [1.0, 1.0])
    m = MuscleModel(rest, {"a": fig6()}, jaw=jaw, static=[1])
    out = m.deform({"a": 1.0}, jaw_deg=30.0)
    assert np.array_equal(out[1], rest[1])


def test_unknown_name_lists_valid_names():
    m = MuscleModel(np.zeros((1, 3)), {"zyg_l": fig6(), "zyg_r": fig6()})
    with pytest.raises(MuscleError, match=r"'nope'.*allowed: one of 'zyg_l', 'zyg_r'"):
        m.deform({"nope": 0.5})


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), 1.5, -1.01, "x"])
def test_bad_activation(bad):
    m = MuscleModel(np.zeros((1, 3)), {"a": fig6()})
    with pytest.raises(MuscleError, match=r"activations\['a'\].*\[-1, 1\]"):
        m.deform({"a": bad})


def test_jaw_angle_without_jaw_and_out_of_range():
    m = MuscleModel(np.zeros((1, 3)), {"a": fig6()})
    with pytest.raises(MuscleError, match="no jaw"):
        m.deform({}, jaw_deg=5.0)
    mj = MuscleModel(np.zeros((1, 3)), {"a": fig6()}, jaw=Jaw((0, 0, 0), (1, 0, 0), [1.0]))
    with pytest.raises(MuscleError, match=r"angle_deg.*\[-90, 90\]"):
        mj.deform({}, jaw_deg=float("nan"))
    with pytest.raises(MuscleError, match=r"angle_deg.*\[-90, 90\]"):
        mj.deform({}, jaw_deg=120.0)


def test_book_method_in_model_is_sequential_friendly():
    # parke-waters-1996 with sequential mode: node (10,0,0) -> 8.2739147598 (test_muscles_linear)
    m = MuscleModel(
        np.array([[10.0, 0, 0]]), {"a": fig6()}, mode="sequential", method="parke-waters-1996"
    )
    np.testing.assert_allclose(m.deform({"a": 1.0}), [[8.2739147598, 0, 0]], atol=1e-9)


def test_deform_returns_fresh_array():
    rest = np.array([[7.0, 0, 0]])
    m = MuscleModel(rest, {"a": fig6()})
    out = m.deform({})
    out[0, 0] = 99.0
    assert m.deform({})[0, 0] == 7.0 and rest[0, 0] == 7.0
