"""Every command that renders speech takes one shared set of rendering options, whose defaults
are :class:`~stimuli.designs.pipeline.stimulus.Settings`' own; ``--face`` and ``--method`` choose the
talker and the coarticulation method on each of them."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from conftest import lipstim
from stimuli.cli.main import build_parser, command_parser
from stimuli.designs.pipeline.stimulus import Settings
from visemes.errors import LipstimError

SPEECH = ("say", "demo", "render", "vcv", "continuum", "mcgurk")
FIELD = {"luminance": "luminance_target"}  # option -> Settings field, where the names differ
# The shared options every speech command has (render: no --method, its tracks are given).
SHARED = {"face", "method", "fps", "size", "view", "rate", "crf", "gl", "antialias", "detail",
          "lighting", "background", "exposure", "luminance"}  # fmt: skip


def rendering_options(command: str) -> dict:
    p = command_parser(build_parser(), command)
    group = next(g for g in p._action_groups if g.title == "rendering")
    return {a.dest: a.default for a in group._group_actions}


@pytest.mark.parametrize("command", SPEECH)
def test_the_shared_options_and_their_defaults_are_the_spec_s(command):
    options = rendering_options(command)
    want = SHARED - ({"method"} if command == "render" else set())
    assert want <= set(options), sorted(want - set(options))
    spec = Settings()
    for dest, default in options.items():
        if command == "render" and dest == "fps":
            assert default is None  # the tracks file's own frame rate
            continue
        assert default == getattr(spec, FIELD.get(dest, dest)), (command, dest)


@pytest.mark.parametrize("command", SPEECH)
def test_every_speech_command_goes_through_the_runner_with_force(command):
    p = command_parser(build_parser(), command)
    dests = {a.dest: a.default for a in p._actions}
    assert dests["force"] is False  # a rerun keeps what is finished unless --force
    # the set commands take --workers (default: render in this process); say and render
    # make one stimulus and take none
    assert p.get_default("workers") == 1
    assert ("workers" in dests) == (command not in ("say", "render"))


def test_render_takes_no_method(tmp_path):
    # Its tracks are given: a --method there would be silently ignored, so it is refused.
    p = lipstim("render", tmp_path / "t.csv", "-o", tmp_path / "x.mp4", "--method", "x")
    assert p.returncode == 2 and "unrecognized arguments: --method" in p.stderr


@pytest.mark.render
def test_say_with_another_face_and_method(tmp_path):
    out = tmp_path / "x.mp4"
    p = lipstim("say", "a/b/a", "--face", "adult_female", "--method", "cohen-massaro-1993",
                    "--size", "64x48", "--blinks", "none", "-o", out, "-q")  # fmt: skip
    assert p.returncode == 0, p.stderr
    side = json.loads(out.with_suffix(".json").read_text())
    assert side["model"]["face"] == "adult_female"
    assert side["model"]["blending"] == "cohen-massaro-1993"
    assert side["settings"]["face"] == "adult_female"


def test_an_unknown_face_is_one_line_and_writes_nothing(tmp_path):
    out = tmp_path / "x.mp4"
    p = lipstim("say", "a/b/a", "--face", "nosuch", "--size", "64x48", "-o", out)
    assert p.returncode == 1
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "unknown face 'nosuch'" in lines[0], p.stderr
    assert "human" in lines[0] and "expressions" not in lines[0]
    assert not out.exists() and not out.with_suffix(".json").exists()


def test_parse_expression_by_hand():
    from stimuli.face.expressions import Layer, parse_expression

    assert parse_expression("happiness").layers == (Layer("happiness", 1.0),)
    assert parse_expression("AU12:0.25").layers == (Layer("AU12", 0.25),)
    timed = parse_expression("happiness:0.4+AU1@0.2-1.05~0.1")
    assert timed.layers == (Layer("happiness", 0.4), Layer("AU1", 1.0, 0.2, 1.05, 0.1))
    assert timed.text() == "happiness:0.4+AU1:1@0.2-1.05~0.1"
    assert timed.label() == "happiness-0.4_and_AU1-1_at0.2-1.05_ramp0.1"
    assert "/" not in timed.label()
    for bad, match in (("joy", "unknown expression 'joy'; valid: happiness"),
                       ("happiness:2", "weight must be a number 0..1"),
                       ("happiness:x", "weight must be a number 0..1"),
                       ("happiness@0.5", "give the time as @START-END"),
                       ("happiness@1-0.5", r"the end \(0.5 s\) must come after the start"),
                       ("happiness@x-1", "the start must be a time in seconds"),
                       ("happiness@0-1e9", "the end must be a time in seconds, 0 to 3600"),
                       ("happiness@0.1-0.3~0.2", "ramps .* longer than half the interval"),
                       ("happiness+joy", "unknown expression 'joy'")):  # fmt: skip
        with pytest.raises(LipstimError, match=match):
            parse_expression(bad)


def test_a_timed_expression_envelope_by_hand():
    """AU1@0.2-1.0~0.1 at 30 fps: 0 up to 0.2 s, raised-cosine ramps over 0.1 s (frame 7 at
    0.2333 s: (1 - cos(pi/3)) / 2 = 0.25; frame 8 at 0.2667 s: 0.75), 1 until 0.9 s, down
    to 0 at 1.0 s; frontalis_inner carries AU1's 0.9 times that."""
    from fractions import Fraction

    from stimuli.face.expressions import expression_track, parse_expression

    track = expression_track(parse_expression("AU1@0.2-1.0~0.1"), None, 36, Fraction(30))
    assert set(track) == {"frontalis_inner"}
    want = np.zeros(36)
    want[6] = 0.0  # 0.2 s: the ramp starts from 0
    want[7], want[8] = 0.25, 0.75
    want[9:28] = 1.0  # 0.3 .. 0.9 s
    want[28], want[29] = 0.75, 0.25  # 0.9333, 0.9667 s
    assert np.allclose(track["frontalis_inner"], 0.9 * want)
    held = expression_track(parse_expression("AU1:0.5"), None, 5, Fraction(25))
    assert np.array_equal(held["frontalis_inner"], np.full(5, 0.45))
    with pytest.raises(LipstimError, match="ends at 2 s, after the video"):
        expression_track(parse_expression("AU1@0.2-2"), None, 36, Fraction(30))
    with pytest.raises(LipstimError, match="ramps .0.25 s each. are longer"):
        expression_track(parse_expression("AU1@0.2-0.6"), None, 36, Fraction(30))


def test_the_design_key_expression():
    from stimuli.batch.params import PARAMS, Context
    from stimuli.batch.values import Bad

    param = next(p for p in PARAMS if p.key == "expression")
    assert param.field == "expression"
    assert param.parse("happiness:0.50", Context(Path("."))) == "happiness:0.5"
    assert param.token("happiness:0.5") == "happiness-0.5"
    assert param.parse("AU12:0.50@0.2-0.90", Context(Path("."))) == "AU12:0.5@0.2-0.9"
    assert param.token("AU12:0.5@0.2-0.9") == "AU12-0.5_at0.2-0.9"
    with pytest.raises(Bad, match="unknown expression"):
        param.parse("joy", Context(Path(".")))


@pytest.mark.render
def test_say_holds_an_expression_over_the_whole_stimulus(tmp_path):
    """happiness:0.5 on a/b/a: its channels are added to every frame of the tracks, the lead-in
    included; the corners are wider than without it, and /b/ still closes the lips."""
    from coarticulation.tracks import Tracks
    from stimuli.face import measures as M
    from stimuli.face.expressions import expression_values
    from stimuli.face.loader import load_face

    runs = {}
    for label, extra in (("plain", ()), ("happy", ("--expression", "happiness:0.5"))):
        out = tmp_path / f"{label}.mp4"
        p = lipstim("say", "a/b/a", *extra, "--lead-in-ms", "200", "--size", "64x48",
                        "--blinks", "none", "-o", out, "-q")  # fmt: skip
        assert p.returncode == 0, p.stderr
        side = json.loads(out.with_suffix(".json").read_text())
        runs[label] = (Tracks.from_csv(out.with_suffix(".tracks.csv")), side)
    tracks, side = runs["happy"]
    assert side["settings"]["expression"] == "happiness:0.5"
    face = load_face()
    want = expression_values("happiness", face.channels, 0.5)
    plain = runs["plain"][0]
    assert tracks.n_frames == plain.n_frames
    for c, v in want.items():
        base = plain.channel(c) if c in plain.channels else 0.0
        expected = base + v if c == "jaw_deg" else np.clip(base + v, 0, 1)
        assert np.allclose(tracks.channel(c), expected), c
    assert tracks.channel("zygomatic_major_l")[0] == pytest.approx(want["zygomatic_major_l"])
    rest_plain, rest_happy = face.pose(plain.frame(0)), face.pose(tracks.frame(0))
    assert M.lip_width_mm(face, rest_happy) > M.lip_width_mm(face, rest_plain) + 2.0
    b = next(s for s in side["phonemes"] if s["symbol"] == "B")
    mid = round((b["start"] + b["end"]) / 2 * 30)
    assert M.lip_aperture_mm(face, face.pose(tracks.frame(mid))) <= 0.5


@pytest.mark.render
def test_say_times_an_expression(tmp_path):
    """AU12@0.3-0.8~0.1 on a/b/a with a 200 ms lead-in: the frames before 0.3 s and after
    0.8 s are the plain stimulus's, byte for byte, and the smile is in the frames between
    (the tracks add AU12's full value from 0.4 to 0.7 s, and the corners are wider there)."""
    from coarticulation.tracks import Tracks
    from stimuli.encode.frames import read_frame
    from stimuli.face import measures as M
    from stimuli.face.expressions import expression_values
    from stimuli.face.loader import load_face

    def pixels(path):
        return read_frame(path)[0].tobytes()

    runs = {}
    for label, extra in (("plain", ()), ("timed", ("--expression", "AU12@0.3-0.8~0.1"))):
        out = tmp_path / label / "aba.mp4"
        p = lipstim("say", "a/b/a", *extra, "--lead-in-ms", "200", "--size", "64x48",
                        "--blinks", "none", "--frames", "png8", "-o", out, "-q")  # fmt: skip
        assert p.returncode == 0, p.stderr
        frames = sorted((out.parent / "aba_frames").glob("*.png"))
        runs[label] = (Tracks.from_csv(out.with_suffix(".tracks.csv")), frames)
    (plain, plain_png), (timed, timed_png) = runs["plain"], runs["timed"]
    assert len(plain_png) == len(timed_png) == plain.n_frames == timed.n_frames
    face = load_face()
    want = expression_values("AU12", face.channels)
    c = "zygomatic_major_l"
    base = plain.channel(c) if c in plain.channels else np.zeros(plain.n_frames)
    t = np.arange(plain.n_frames) / 30
    outside, apex = (t <= 0.3 + 1e-9) | (t >= 0.8 - 1e-9), (t >= 0.4) & (t <= 0.7)
    assert np.allclose(timed.channel(c)[outside], base[outside])
    assert np.allclose(timed.channel(c)[apex], np.clip(base[apex] + want[c], 0, 1))
    for k in np.flatnonzero(outside):
        assert pixels(plain_png[k]) == pixels(timed_png[k]), k
    assert sum(pixels(plain_png[k]) != pixels(timed_png[k])
               for k in np.flatnonzero(apex)) == apex.sum()  # fmt: skip
    k = int(np.flatnonzero(apex)[0])
    wide, narrow = face.pose(timed.frame(k)), face.pose(plain.frame(k))
    assert M.lip_width_mm(face, wide) > M.lip_width_mm(face, narrow) + 2.0
