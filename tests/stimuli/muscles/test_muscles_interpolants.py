"""Fall-off ramps: hand values, the ramp contract, registry errors, custom callables."""

import numpy as np
import pytest

from stimuli.muscles import RAMPS, LinearMuscle, MuscleError


@pytest.mark.parametrize("name", sorted(RAMPS))
def test_ramp_contract(name):
    x = np.linspace(0, 1, 1001)
    y = RAMPS[name](x)
    assert y[0] == pytest.approx(1.0) and y[-1] == pytest.approx(0.0, abs=1e-12)
    assert np.all(np.diff(y) <= 1e-15) and np.all((y >= -1e-15) & (y <= 1 + 1e-15))


def test_hand_values():
    # cosine(0.5) = cos(pi/4) = 0.7071067812; linear(0.25) = 0.75;
    # smoothstep(0.25) = 1 - 0.0625*(3 - 0.5) = 0.84375, smoothstep(0.5) = 0.5
    # gaussian(0.5) = (exp(-0.25/0.32) - exp(-1/0.32)) / (1 - exp(-1/0.32))
    #               = (0.4578333618 - 0.0439369336) / 0.9560630664 = 0.4138964282 / 0.9560630664
    #               = 0.4329175
    assert RAMPS["cosine"](np.array(0.5)) == pytest.approx(0.7071067812)
    assert RAMPS["linear"](np.array(0.25)) == pytest.approx(0.75)
    assert RAMPS["smoothstep"](np.array(0.25)) == pytest.approx(0.84375)
    assert RAMPS["smoothstep"](np.array(0.5)) == pytest.approx(0.5)
    assert RAMPS["gaussian"](np.array(0.5)) == pytest.approx(0.4329175, abs=1e-7)


def test_smoothstep_makes_the_zone_edge_smooth():
    # the angular factor near the edge: cosine has slope pi/2, smoothstep slope 0, so the
    # smoothstep field a hair inside the edge is orders of magnitude smaller
    p = 7.0 * np.array([[np.cos(np.radians(34.9)), np.sin(np.radians(34.9)), 0.0]])
    cos_m = LinearMuscle((0, 0, 0), (1, 0, 0), 35, 7, 14, 0.75)
    ss_m = LinearMuscle((0, 0, 0), (1, 0, 0), 35, 7, 14, 0.75, interpolant="smoothstep")
    assert np.linalg.norm(ss_m.field(p)) < 0.05 * np.linalg.norm(cos_m.field(p))


def test_custom_callable_and_registry_is_read_only():
    m = LinearMuscle((0, 0, 0), (1, 0, 0), 35, 7, 14, 0.75, interpolant=lambda x: 1 - x)
    lin = LinearMuscle((0, 0, 0), (1, 0, 0), 35, 7, 14, 0.75, interpolant="linear")
    p = np.array([[5.0, 1.0, 0.0], [10.0, -2.0, 0.5]])
    np.testing.assert_allclose(m.field(p), lin.field(p))
    with pytest.raises(TypeError):
        RAMPS["mine"] = lambda x: 1 - x  # type: ignore[index]


def test_bad_ramps_rejected():
    with pytest.raises(MuscleError, match="one of 'cosine', 'linear', 'smoothstep', 'gaussian'"):
        LinearMuscle((0, 0, 0), (1, 0, 0), 35, 7, 14, 0.75, interpolant="quintic")
    with pytest.raises(MuscleError, match="not a ramp"):
        LinearMuscle((0, 0, 0), (1, 0, 0), 35, 7, 14, 0.75, interpolant=lambda x: x * x)
    with pytest.raises(MuscleError, match="raised"):
        LinearMuscle((0, 0, 0), (1, 0, 0), 35, 7, 14, 0.75, interpolant=lambda x: 1 / 0)
    with pytest.raises(MuscleError, match="interpolant"):
        LinearMuscle((0, 0, 0), (1, 0, 0), 35, 7, 14, 0.75, interpolant=3)
