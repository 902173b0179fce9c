"""Every command that renders speech takes one shared set of rendering options, whose defaults
are :class:`~stimuli.designs.pipeline.stimulus.Settings`' own; ``--face`` and ``--method`` choose the
talker and the coarticulation method on each of them."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from conftest import run_lipstim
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
    p = run_lipstim("render", tmp_path / "t.csv", "-o", tmp_path / "x.mp4", "--method", "x")
    assert p.returncode == 2 and "unrecognized arguments: --method" in p.stderr


@pytest.mark.render
def test_say_with_another_face_and_method(tmp_path):
    out = tmp_path / "x.mp4"
    p = run_lipstim("say", "a/b/a", "--face", "adult_female", "--method", "cohen-massaro-1993",
                    "--size", "64x48", "--blinks", "none", "-o", out, "-q")  # fmt: skip
    assert p.returncode == 0, p.stderr
    side = json.loads(out.with_suffix(".json").read_text())
    assert side["model"]["face"] == "adult_female"
    assert side["model"]["blending"] == "cohen-massaro-1993"
    assert side["settings"]["face"] == "adult_female"


def test_an_unknown_face_is_one_line_and_writes_nothing(tmp_path):
    out = tmp_path / "x.mp4"
    p = run_lipstim("say", "a/b/a", "--face", "nosuch", "--size", "64x48", "-o", out)
    assert p.returncode == 1
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "unknown face 'nosuch'" in lines[0], p.stderr
    assert "human" in lines[0] and "expressions" not in lines[0]
    assert not out.exists() and not out.with_suffix(".json").exists()


def test_parse_expression_by_hand():
    from stimuli.face.expressions import parse_expression

    assert parse_expression("happiness") == ("happiness", 1.0)
    assert parse_expression("AU12:0.25") == ("AU12", 0.25)
    for bad, match in (("joy", "unknown expression 'joy'; valid: happiness"),
                       ("happiness:2", "weight must be a number 0..1"),
                       ("happiness:x", "weight must be a number 0..1")):  # fmt: skip
        with pytest.raises(LipstimError, match=match):
            parse_expression(bad)


def test_the_design_key_expression():
    from stimuli.batch.params import PARAMS, Context
    from stimuli.batch.values import Bad

    param = next(p for p in PARAMS if p.key == "expression")
    assert param.field == "expression"
    assert param.parse("happiness:0.50", Context(Path("."))) == "happiness:0.5"
    assert param.token("happiness:0.5") == "happiness-0.5"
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
        p = run_lipstim("say", "a/b/a", *extra, "--lead-in-ms", "200", "--size", "64x48",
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
