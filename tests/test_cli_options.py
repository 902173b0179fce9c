"""Every command that renders speech takes one shared set of rendering options, whose defaults
are :class:`~stimuli.designs.stimulus.Settings`' own; ``--face`` and ``--method`` choose the
talker and the coarticulation method on each of them."""

from __future__ import annotations

import json

import pytest

from conftest import run_lipstim
from stimuli.cli.main import build_parser, command_parser
from stimuli.designs.stimulus import Settings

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
    assert len(lines) == 1 and "nosuch" in lines[0] and "human" in lines[0], p.stderr
    assert not out.exists() and not out.with_suffix(".json").exists()
