"""The command-line conventions, for every ``lipstim`` command, through the real command in a
fresh process: ``--help`` exits 0 with the command's usage and an example; an unknown option
is a usage error (exit 2, the command's usage, one ``lipstim COMMAND: error:`` line); bad
input is a user error (exit 1, exactly one ``lipstim: error:`` line saying what and where);
never a traceback, and nothing is written."""

from __future__ import annotations

import pytest

from tests.conftest import lipstim

# What each command needs besides the bad option, so that the option is the only problem.
# Paths are made absolute under the test's tmp_path ("T/...").  Every command the parser has
# must be listed here (test_every_command_is_covered).
VALID_ARGS = {
    "say": ("a/b/a", "-o", "T/x.mp4"),
    "demo": ("-o", "T/demo"),
    "phonemes": ("a/b/a",),
    "tracks": ("a/b/a", "-o", "T/x.csv"),
    "face": (),
    "rig": ("T/m.ply", "--landmarks", "T/l.toml", "-o", "T/r.toml"),
    "check-rig": ("T/r.toml",),
    "still": ("-o", "T/x.png"),
    "vcv": ("-o", "T/set"),
    "degrade": ("T/v.mp4", "-o", "T/out"),
    "review": ("T/set",),
    "continuum": ("b", "d", "-o", "T/c"),
    "render": ("T/t.csv", "-o", "T/x.mp4"),
    "mcgurk": ("--visual", "g", "--audio", "b", "-o", "T/m"),
    "batch": ("T/d.toml", "-o", "T/b"),
    "doctor": (),
}

# One bad input per command: (arguments, a piece of the one-line message).  The message
# must name what is wrong and where (the file, the phoneme and its position, the option).
USER_ERRORS = {
    "say": (("a/x/a", "-o", "T/x.mp4"), "'x' (position 2 of 'a/x/a') is not a shorthand phoneme"),
    "demo": (("--consonants", "b,x", "-o", "T/demo"), "'x' (position 2 of 'a/x/a')"),
    "phonemes": (("a/x/a",), "'x' (position 2 of 'a/x/a') is not a shorthand phoneme; valid: a,"),
    "tracks": (("a/b/a", "-o", "T/x.txt"), "output 'T/x.txt' must end in .csv or .json"),
    "face": (("nosuchface",), "'nosuchface'"),
    "rig": (("T/m.ply", "--landmarks", "T/l.toml", "-o", "T/r.toml"), "mesh T/m.ply: no such file"),
    "check-rig": (("T/r.toml",), "no rig file T/r.toml; make a rig with lipstim rig"),
    "still": (("--phoneme", "XX", "-o", "T/x.png"), "unknown phoneme 'XX'; valid: sil, AA,"),
    "vcv": (("--consonants", "b,x", "--vowels", "a", "-o", "T/set"), "'x' (position 2 of 'a/x/a')"),
    "degrade": (("T/v.mp4", "--apply", "blur:sigma=1", "-o", "T/out"), "no video T/v.mp4"),
    "review": (("T/empty",), "no stimulus sidecars (*.json) in T/empty"),
    "continuum": (("b", "x", "-o", "T/c"), "second consonant 'x' is not a consonant"),
    "render": (("T/t.csv", "-o", "T/x.mp4"), "no tracks file T/t.csv"),
    "mcgurk": (("--visual", "x", "--audio", "b", "-o", "T/m"), "'x' (position 2 of 'a/x/a')"),
    "batch": (("T/d.toml", "-o", "T/b"), "T/d.toml: cannot read (No such file or directory)"),
    # doctor takes no input: its user error is a machine without espeak-ng on PATH.
    "doctor": ((), "lipstim is not ready; see the problems listed above"),
}


def _paths(args, tmp_path):
    return [str(tmp_path / a[2:]) if a.startswith("T/") else a for a in args]


def _commands():
    import argparse

    from stimuli.cli.main import build_parser

    for action in build_parser()._actions:
        if isinstance(action, argparse._SubParsersAction):
            return list(action.choices)
    return []


def test_every_command_is_covered():
    assert sorted(VALID_ARGS) == sorted(_commands())
    assert sorted(USER_ERRORS) == sorted(_commands())


@pytest.mark.parametrize("name", sorted(VALID_ARGS))
def test_help_exits_0_with_usage_and_an_example(name):
    proc = lipstim(name, "--help")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith(f"usage: lipstim {name} ")
    assert f"\n  lipstim {name}" in proc.stdout or f" lipstim {name} " in proc.stdout
    assert proc.stderr == ""


@pytest.mark.parametrize("name", sorted(VALID_ARGS))
def test_unknown_option_is_a_usage_error(name, tmp_path):
    proc = lipstim(name, *_paths(VALID_ARGS[name], tmp_path), "--no-such-option")
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert lines[0].startswith(f"usage: lipstim {name} ")  # this command's usage, not the top's
    assert (
        lines[-1] == f"lipstim {name}: error: unrecognized arguments: --no-such-option (see --help)"
    )
    assert sum("error:" in line for line in lines) == 1
    assert proc.stdout == ""
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("name", sorted(USER_ERRORS))
def test_bad_input_is_one_line_and_exit_1(name, tmp_path):
    args, message = USER_ERRORS[name]
    env = None
    if name == "review":
        (tmp_path / "empty").mkdir()
    if name == "doctor":
        env = {"PATH": str(tmp_path)}  # an empty folder: no espeak-ng on PATH
    proc = lipstim(name, *_paths(args, tmp_path), env=env)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("lipstim: error: ")
    assert message.replace("T/", f"{tmp_path}/") in lines[0]
    if name == "doctor":
        assert "espeak-ng   MISSING" in proc.stdout  # the report says which and how to fix it
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == (["empty"] if name == "review" else [])  # nothing written, not even a folder


def test_top_level_usage_errors():
    none = lipstim()
    assert none.returncode == 2 and none.stdout.startswith("usage: lipstim ")
    bogus = lipstim("bogus")
    assert bogus.returncode == 2 and "Traceback" not in bogus.stderr
    assert bogus.stderr.strip().splitlines()[-1].startswith("lipstim: error: argument COMMAND")
    assert lipstim("--help").returncode == 0
    quiet_after = lipstim("phonemes", "a/b/a", "-q")
    quiet_before = lipstim("-q", "phonemes", "a/b/a")
    assert quiet_after.returncode == quiet_before.returncode == 0
    assert quiet_after.stdout == quiet_before.stdout
    assert quiet_after.stdout.split()[:3] == ["sil", "0.000000", "0.300000"]


def test_control_characters_in_input_are_escaped_in_errors(tmp_path):
    """An ESC or BEL in an argument (or a label) cannot drive the terminal or break the
    one-line error: it is written as an escape."""
    from stimuli.cli.main import printable

    assert printable("a\x1b[2Jb\x07c\nd é") == "a\\x1b[2Jb\\x07c\\nd é"
    proc = lipstim("say", "a/b/a", "--face", "bad\x1b[31mname\x07", "-o", tmp_path / "x.mp4")
    assert proc.returncode == 1
    assert "\x1b" not in proc.stderr and "\x07" not in proc.stderr
    assert "unknown face 'bad\\x1b[31mname\\x07'" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
