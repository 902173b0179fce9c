"""Continua in track space: endpoints, time-aligned blending, spacing, sweeps, names.

No rendering here (tests/stimuli/designs/test_continuum_e2e.py renders); the face is posed and measured
through the real muscle model, and the endpoints are compared with what the real
``lipstim tracks`` command writes."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from conftest import lipstim
from stimuli.designs.pipeline.stimulus import Settings
from stimuli.designs.sets.continuum import continuum_step_tracks, plan_continuum, step_tracks
from stimuli.designs.sets.continuum_spacing import space
from stimuli.face import measures
from visemes.errors import LipstimError


def lipstim_tracks_csv(tmp_path, token, *extra) -> str:
    out = tmp_path / f"{token.replace('/', '')}.csv"
    proc = lipstim("tracks", token, "-o", out, *extra)
    assert proc.returncode == 0, proc.stderr
    return out.read_text()


def rows(text: str) -> list[list[float]]:
    return [[float(v) for v in r] for r in list(csv.reader(text.splitlines()))[1:]]


@pytest.mark.parametrize(
    ("first", "second", "context", "tokens", "fps"),
    [
        ("b", "d", "a_a", ("a/b/a", "a/d/a"), "30"),
        # different durations and frame counts (69 and 70 frames at 60 fps), ARPAbet names
        ("B", "TH", "i_u", ("i/b/u", "i/th/u"), "60"),
        # a vowel without shorthand letters: the tokens are ARPAbet
        ("b", "D", "AE_IY", ("AE1 B IY1", "AE1 D IY1"), "30"),
    ],
)
def test_endpoints_are_the_pure_tokens_of_lipstim_tracks(
    tmp_path, first, second, context, tokens, fps
):
    expected = [lipstim_tracks_csv(tmp_path, t, "--fps", fps) for t in tokens]
    s = Settings(fps=fps)
    plan = plan_continuum(first, second, tmp_path, s, context=context, steps=4)
    assert step_tracks(plan, plan.steps[0]).to_csv() == expected[0]
    assert step_tracks(plan, plan.steps[-1]).to_csv() == expected[1]
    # the per-step library function a batch runner calls gives the same, byte for byte
    assert continuum_step_tracks(first, second, context, 0.0, s).to_csv() == expected[0]
    assert continuum_step_tracks(first, second, context, 1.0, s).to_csv() == expected[1]
    assert len(rows(expected[0])) != len(rows(expected[1])) or fps == "30"


def test_interior_steps_lie_between_the_endpoints_and_move_monotonically(tmp_path):
    a, d = (np.array(rows(lipstim_tracks_csv(tmp_path, t))) for t in ("a/b/a", "a/d/a"))
    plan = plan_continuum("b", "d", tmp_path, Settings(), steps=7)
    steps = [step_tracks(plan, s) for s in plan.steps]
    col = steps[0].channels.index("jaw_deg") + 1  # +1: the CSV's time column
    jaw = np.stack([s.channel("jaw_deg") for s in steps])  # (7 steps, 35 frames)
    lo, hi = np.minimum(a[:, col], d[:, col]), np.maximum(a[:, col], d[:, col])
    assert np.all((jaw >= lo - 1e-12) & (jaw <= hi + 1e-12))
    differs = np.abs(d[:, col] - a[:, col]) > 0.5
    assert differs.sum() >= 8  # /d/ keeps the jaw open where /b/ closes it (0.43-0.7 s)
    sign = np.sign(d[:, col] - a[:, col])
    assert np.all(np.diff(jaw[:, differs], axis=0) * sign[differs] > 0)
    # labels: the first endpoint's below alpha 0.5, the second's from 0.5 on
    consonants = [s.segments[2].symbol for s in steps]
    assert consonants == ["B", "B", "B", "D", "D", "D", "D"]


def test_an_interior_value_by_hand_equal_durations(tmp_path):
    # a/b/a and a/d/a have the same segment times, so the warp is the identity and step
    # alpha = 0.25 is 0.75 * aba + 0.25 * ada frame by frame.
    a, d = (rows(lipstim_tracks_csv(tmp_path, t)) for t in ("a/b/a", "a/d/a"))
    tr = continuum_step_tracks("b", "d", "a_a", 0.25, Settings())
    j = tr.channels.index("lip_closure")
    n = 18  # t = 0.6 s, inside /b/ (0.52-0.62 s)
    assert a[n][j + 1] == pytest.approx(1.0)  # closure held through the bilabial
    assert tr.values[n, j] == pytest.approx(0.75 * a[n][j + 1] + 0.25 * d[n][j + 1], abs=1e-12)


def test_an_interior_value_by_hand_time_warped(tmp_path):
    # At 60 fps: a/b/a is 69 frames, /b/ 0.52-0.62 s; a/th/a is 70 frames, /th/ 0.52-0.64 s.
    # Step alpha 0.5: floor(0.5 * 69 + 0.5 * 70 + 0.5) = 70 frames, consonant 0.52-0.63 s.
    a, th = (rows(lipstim_tracks_csv(tmp_path, t, "--fps", "60")) for t in ("a/b/a", "a/th/a"))
    assert (len(a), len(th)) == (69, 70)
    tr = continuum_step_tracks("b", "th", "a_a", 0.5, Settings(fps="60"))
    assert tr.n_frames == 70
    assert [(s.symbol, s.start, s.end) for s in tr.segments[2:4]] == [
        ("TH", 0.52, 0.63),
        ("AA", 0.63, 0.85),
    ]
    n = 37
    t = 37 / 60  # 0.61667 s: (t - 0.52) / 0.11 of the way through the step's consonant
    u = (t - 0.52) / 0.11
    t_b, t_th = 0.52 + u * 0.10, 0.52 + u * 0.12  # the same fraction of each endpoint's
    j = tr.channels.index("jaw_deg") + 1

    def read(table, time):  # linear between that token's frames at 60 fps
        k = int(np.floor(time * 60))
        f = time * 60 - k
        return (1 - f) * table[k][j] + f * table[k + 1][j]

    expected = 0.5 * read(a, t_b) + 0.5 * read(th, t_th)
    assert tr.values[n, j - 1] == pytest.approx(expected, abs=1e-9)
    assert read(a, t_b) != pytest.approx(read(th, t_th), abs=1e-3)  # the warp matters here


def aperture_at_release(face, tracks, release: float) -> float:
    """Pose the face at ``release`` s, linearly between the step's two bracketing frames."""
    k = int(np.floor(release * 30))
    f = release * 30 - k
    values = (1 - f) * tracks.values[k] + f * tracks.values[k + 1]
    return measures.lip_aperture_mm(
        face, face.pose(dict(zip(tracks.channels, values, strict=True)))
    )


def test_equal_aperture_spacing_gives_evenly_spaced_measured_aperture(tmp_path, face):
    s = Settings()
    even = plan_continuum("b", "d", tmp_path, s, steps=5, spacing="aperture", face=face)
    flat = plan_continuum("b", "d", tmp_path, s, steps=5, spacing="linear", face=face)
    # /b/ and /d/ are released at the end of the consonant, 0.62 s, in every step
    measured = {
        name: [aperture_at_release(face, step_tracks(p, st), 0.62) for st in p.steps]
        for name, p in (("even", even), ("flat", flat))
    }
    gaps = np.diff(measured["even"])
    # The alphas are solved to 1e-10 by bisection and the aperture changes by < 30 mm per
    # unit alpha, so the measured steps are equal to ~3e-9 mm; 1e-6 mm allows float noise in
    # re-reading the frames here.
    assert np.ptp(gaps) < 1e-6
    assert gaps.min() > 2.0  # 0.01 mm (/b/ at its release) to 13.7 mm (/d/) in 4 steps
    assert measured["even"] == pytest.approx(list(even.axes[0].spacing.values), abs=1e-9)
    linear_gaps = np.diff(measured["flat"])
    assert linear_gaps.max() / linear_gaps.min() > 3  # the aperture grows ~quadratically
    alphas = [st.alpha for st in even.steps]
    assert alphas[0] == 0.0 and alphas[-1] == 1.0
    assert alphas[1] > 0.4  # linear would be 0.25


def test_metric_spacing_refuses_a_non_monotone_or_flat_metric(face):
    with pytest.raises(LipstimError, match="not strictly monotone"):
        # the jaw opens to 26 degrees at p = 0.56 and closes again to 12
        space("aperture", 5, lambda p: {"jaw_deg": 12 * p + 20 * np.sin(np.pi * p)}, face)
    with pytest.raises(LipstimError, match="at both endpoints"):
        space("aperture", 5, lambda p: {"jaw_deg": 6.0}, face)
    with pytest.raises(LipstimError, match="valid: linear, aperture, width, protrusion, jaw"):
        space("loudness", 5, lambda p: {}, face)
    with pytest.raises(LipstimError, match="at both endpoints"):  # /b/ and /p/ look alike
        plan_continuum("b", "p", "out", Settings(), spacing="aperture", face=face)


def test_sweep_sets_the_channel_over_the_consonant_and_leaves_the_vowel_midpoints(tmp_path, face):
    base = np.array(rows(lipstim_tracks_csv(tmp_path, "a/b/a")))
    plan = plan_continuum("b", None, tmp_path, Settings(), steps=3, sweeps=["lip_rounding=0:1"])
    assert [st.name for st in plan.steps] == ["aba_w1", "aba_w2", "aba_w3"]
    col = plan.first_tracks.channels.index("orbicularis_oris")
    times = base[:, 0]
    inside = (times >= 0.52) & (times <= 0.62)  # /b/
    outside = (times <= 0.41) | (times >= 0.73)  # before / after the vowels' midpoints
    protrusion = []
    for st, value in zip(plan.steps, (0.0, 0.5, 1.0), strict=True):
        tr = step_tracks(plan, st)
        assert np.all(tr.values[inside, col] == value)
        np.testing.assert_array_equal(tr.values[outside], base[outside, 1:])
        others = [j for j in range(len(tr.channels)) if j != col]
        np.testing.assert_array_equal(tr.values[:, others], base[:, 1:][:, others])
        n = 17  # 0.567 s, mid-closure
        protrusion.append(measures.lip_protrusion_mm(face, face.pose(tr.frame(n))))
    assert protrusion[0] < protrusion[1] < protrusion[2]
    # a bilateral muscle name sets both sides
    plan = plan_continuum("b", None, tmp_path, Settings(), steps=2, sweeps=["risorius=0:0.8"])
    tr = step_tracks(plan, plan.steps[1])
    for side in ("risorius_l", "risorius_r"):
        assert np.all(tr.channel(side)[inside] == 0.8)


def test_two_dimensional_grid_names_and_values(tmp_path):
    plan = plan_continuum("b", "d", tmp_path, Settings(), steps="5x3", sweeps=["jaw_deg=2:12"])
    names = [st.name for st in plan.steps]
    assert len(names) == 15 == len(set(names))
    assert names[:4] == ["aba-ada_s1_w1", "aba-ada_s1_w2", "aba-ada_s1_w3", "aba-ada_s2_w1"]
    assert names[-1] == "aba-ada_s5_w3"
    st = plan.steps[names.index("aba-ada_s2_w3")]
    assert st.alpha == 0.25 and [(sw.name, v) for sw, v in st.sweeps] == [("jaw_deg", 12.0)]
    assert all(p.out == tmp_path / f"{p.name}.mp4" for p in plan.steps)
    arpabet = plan_continuum("b", "D", tmp_path, Settings(), context="AE_IY", steps=2)
    assert [s.name for s in arpabet.steps] == ["ae-b-i-ae-d-i_s1", "ae-b-i-ae-d-i_s2"]
    many = plan_continuum("b", "d", tmp_path, Settings(), steps=11)
    assert [s.name for s in many.steps][:2] == ["aba-ada_s01", "aba-ada_s02"]
    assert many.steps[-1].name == "aba-ada_s11"


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"first": "q"}, "first consonant 'q' is not a consonant; .* b, .*th"),
        ({"first": "a"}, "'a' is not a consonant"),
        ({"context": "a"}, "--context 'a' must be VOWEL_VOWEL"),
        ({"context": "a_b"}, "vowel 'b' is not a vowel"),
        ({"steps": "1"}, "each axis needs at least 2"),
        ({"steps": "5x3"}, "gives 2 axes but the continuum has 1"),
        ({"steps": "five"}, "must be N or NxM"),
        ({"spacing": "equal"}, "unknown --spacing 'equal'; valid: linear, aperture"),
        (
            {"sweeps": ["rounding=0:1"]},
            "no channel or dimension 'rounding'; valid: jaw_deg, .*lip_rounding",
        ),
        ({"sweeps": ["lip_rounding=0:2"]}, "outside channel orbicularis_oris's range, 0 to 1"),
        ({"sweeps": ["lip_rounding"]}, "must be NAME=LO:HI"),
        ({"sweeps": ["jaw_deg=1:2", "smile=0:1"]}, "3 axes; a continuum has at most 2"),
        ({"second": None}, "give a second consonant"),
        ({"second": "b"}, "the two consonants are the same"),
    ],
)
def test_bad_continuum_arguments_are_one_line_errors(tmp_path, kwargs, message):
    args = {"first": "b", "second": "d", "steps": 3, "context": "a_a", **kwargs}
    with pytest.raises(LipstimError, match=message) as info:
        plan_continuum(args.pop("first"), args.pop("second"), tmp_path, Settings(), **args)
    assert "\n" not in str(info.value)
