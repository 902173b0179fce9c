"""Every constructor/argument error names the bad parameter and the allowed range or names."""

import numpy as np
import pytest

from stimuli.muscles import Jaw, LinearMuscle, MuscleError, MuscleModel, SphincterMuscle

OK = dict(
    attachment=(0, 0, 0),
    insertion=(10, 0, 0),
    zone=35,
    fall_start=7,
    fall_finish=14,
    spring=0.75,
)


def lin(**kw):
    return LinearMuscle(**{**OK, **kw})


def sph(**kw):
    return SphincterMuscle(**{**dict(center=(0, 0, 0), semi_axes=(20, 10), tension=0.5), **kw})


CASES = [
    # (callable, substrings the one-line message must contain)
    (lambda: lin(zone=0), ["zone", "(0, 90)"]),
    (lambda: lin(zone=90), ["zone", "(0, 90)"]),
    (lambda: lin(zone=float("nan")), ["zone", "(0, 90)"]),
    (lambda: lin(fall_start=0), ["fall_start", "(0, inf)"]),
    (lambda: lin(fall_start=-1), ["fall_start", "(0, inf)"]),
    (lambda: lin(fall_finish=7), ["fall_finish", "(7, inf)"]),
    (lambda: lin(fall_finish=5), ["fall_finish", "(7, inf)"]),
    (lambda: lin(spring=1.0), ["spring", "(0, 1)"]),
    (lambda: lin(spring=0), ["spring", "(0, 1)"]),
    (lambda: lin(elasticity=0.5), ["elasticity", "[1, inf)"]),
    (lambda: lin(elasticity=float("inf")), ["elasticity", "[1, inf)"]),
    (lambda: lin(attachment=(0, 0)), ["attachment", "3 finite numbers"]),
    (lambda: lin(attachment=(0, np.nan, 0)), ["attachment", "3 finite numbers"]),
    (lambda: lin(insertion=(0, 0, 0)), ["insertion", "other than the attachment"]),
    (lambda: lin(interpolant="cubic"), ["interpolant", "'cosine', 'linear', 'smoothstep'"]),
    (lambda: lin(interpolant=lambda x: x), ["interpolant", "f(0)=1, f(1)=0"]),
    (
        lambda: lin().displace([[1, 0, 0]], 1.0, method="waters"),
        ["method", "'waters1987', 'parke-waters-1996'"],
    ),
    (
        lambda: lin().field([[1, 0, 0]], method="book"),
        ["method", "'waters1987', 'parke-waters-1996'"],
    ),
    (lambda: lin().displace([[1, 0, 0]], float("nan")), ["activation", "[-1, 1]"]),
    (lambda: lin().displace([[1, 0, 0]], 2.0), ["activation", "[-1, 1]"]),
    (lambda: lin().displace([[1, 0]], 1.0), ["points", "(N, 3)"]),
    (lambda: lin().displace([[1, 0, np.inf]], 1.0), ["points", "(N, 3)"]),
    (lambda: sph(tension=1.0), ["tension", "(0, 1)"]),
    (lambda: sph(tension=-0.1), ["tension", "(0, 1)"]),
    (lambda: sph(semi_axes=(0, 10)), ["Lx", "(0, inf)"]),
    (lambda: sph(semi_axes=(10, -1)), ["Ly", "(0, inf)"]),
    (lambda: sph(semi_axes=5), ["semi_axes", "(Lx, Ly)"]),
    (lambda: sph(elasticity=0.9), ["elasticity", "[1, inf)"]),
    (lambda: sph(protrusion=np.nan), ["protrusion", "finite"]),
    (lambda: sph(center=(1, 2)), ["center", "3 finite numbers"]),
    (lambda: sph(axes=np.diag([1, 1, -1])), ["axes", "right-handed"]),
    (lambda: sph(axes=np.ones((3, 3))), ["axes", "orthonormal"]),
    (lambda: sph(depth=0), ["depth", "(0, inf)"]),
    (lambda: sph().displace([[0, 0, 0]], np.nan), ["activation", "[-1, 1]"]),
    (lambda: Jaw((0, 0, 0), (0, 0, 0), [1]), ["axis", "non-zero"]),
    (lambda: Jaw((0, 0), (1, 0, 0), [1]), ["pivot", "3 finite numbers"]),
    (lambda: Jaw((0, 0, 0), (1, 0, 0), [1.2]), ["weights", "[0, 1]"]),
    (lambda: Jaw((0, 0, 0), (1, 0, 0), [np.nan]), ["weights", "[0, 1]"]),
    (lambda: Jaw((0, 0, 0), (1, 0, 0), [[1.0]]), ["weights", "1-D"]),
    (lambda: Jaw((0, 0, 0), (1, 0, 0), [1.0]).rotate([[0, 1, 0]], 91), ["angle_deg", "[-90, 90]"]),
    (lambda: Jaw((0, 0, 0), (1, 0, 0), [1.0]).rotate([[0, 1, 0]] * 2, 9), ["points", "(1, 3)"]),
    (lambda: MuscleModel(np.zeros((2, 2)), {}), ["rest", "(N, 3)"]),
    (
        lambda: MuscleModel(np.zeros((1, 3)), {}, mode="parallel"),
        ["mode", "'summed', 'sequential'"],
    ),
    (lambda: MuscleModel(np.zeros((1, 3)), {}, method="w87"), ["method", "'waters1987'"]),
    (lambda: MuscleModel(np.zeros((1, 3)), {}, bound_ceiling=0), ["bound_ceiling", "(0, inf)"]),
    (
        lambda: MuscleModel(np.zeros((1, 3)), {"a": 3}),
        ["muscles['a']", "LinearMuscle or SphincterMuscle"],
    ),
    (lambda: MuscleModel(np.zeros((1, 3)), [lin()]), ["muscles", "mapping"]),
    (lambda: MuscleModel(np.zeros((1, 3)), {}, rigid={"teeth": [0]}), ["rigid", "only with a jaw"]),
    (
        lambda: MuscleModel(np.zeros((1, 3)), {}, jaw=Jaw((0, 0, 0), (1, 0, 0), [1, 1])),
        ["jaw", "one per rest node (1)"],
    ),
    (
        lambda: MuscleModel(
            np.zeros((1, 3)), {}, jaw=Jaw((0, 0, 0), (1, 0, 0), [1]), rigid={"t": [3]}
        ),
        ["rigid['t']", "[0, 0]"],
    ),
    (lambda: MuscleModel(np.zeros((1, 3)), {"a": lin()}).deform({"b": 1}), ["'b'", "one of 'a'"]),
    (
        lambda: MuscleModel(np.zeros((1, 3)), {"a": lin()}).deform([("a", 1)]),
        ["activations", "mapping"],
    ),
]


@pytest.mark.parametrize("make, needles", CASES)
def test_message_names_parameter_and_range(make, needles):
    with pytest.raises(MuscleError) as info:
        make()
    msg = str(info.value)
    assert "\n" not in msg
    assert "allowed" in msg
    for needle in needles:
        assert needle in msg, (needle, msg)


def test_muscle_error_is_a_value_error():
    assert issubclass(MuscleError, ValueError)


def test_good_constants_accepted():
    lin()
    lin(zone=89.9, spring=0.999, elasticity=1.0, interpolant="gaussian")
    sph(axes=np.eye(3), depth=5.0, protrusion=-2.0)
