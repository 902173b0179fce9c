"""docs/commands.md is what tools/cli_reference.py makes from the real parser, and every
command the issue names exists and has --help with an example."""

from __future__ import annotations

import importlib.util
import re
import shlex
import subprocess
import sys

import pytest

from tests.conftest import ROOT

# The commands users need; the parser may have more (degrade, review).
ISSUE_COMMANDS = (
    "say",
    "phonemes",
    "tracks",
    "render",
    "still",
    "vcv",
    "continuum",
    "mcgurk",
    "batch",
    "face",
    "rig",
    "check-rig",
    "doctor",
    "demo",
)


def _tool():
    spec = importlib.util.spec_from_file_location("cli_reference", ROOT / "tools/cli_reference.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _commands():
    from stimuli.cli.main import build_parser

    return _tool().subcommands(build_parser())


def test_committed_reference_is_what_the_parser_gives():
    committed = (ROOT / "docs/commands.md").read_text(encoding="utf-8")
    fresh = _tool().reference()
    assert committed == fresh, "docs/commands.md is stale: run python tools/cli_reference.py"


def test_every_issue_command_exists_and_is_in_the_reference():
    names = [name for name, _, _ in _commands()]
    assert set(ISSUE_COMMANDS) <= set(names), set(ISSUE_COMMANDS) - set(names)
    text = (ROOT / "docs/commands.md").read_text(encoding="utf-8")
    headings = re.findall(r"^## `lipstim ([a-z-]+)`$", text, flags=re.M)
    assert headings == names  # one section per command, in the parser's order


@pytest.mark.parametrize("name", [n for n, _, _ in _commands()])
def test_every_command_has_a_summary_description_and_an_example(name):
    (summary, parser) = next((h, p) for n, h, p in _commands() if n == name)
    assert summary and parser.description, name
    examples = [
        line.strip()
        for line in (parser.epilog or "").splitlines()
        if re.match(rf"\s*(\S+=\S+ )?lipstim {re.escape(name)}(\s|$)", line)
    ]
    assert examples, f"lipstim {name} --help shows no 'lipstim {name} ...' example"
    # Each example parses: it is a real command line, not prose (file names aside).
    from stimuli.cli.main import build_parser, join_signed_lists

    for example in examples:
        line = example.split("  ")[0]  # drop a trailing comment after two spaces
        if line.endswith("\\"):
            continue  # continued on the next line
        argv = shlex.split(line)
        argv = argv[argv.index("lipstim") + 1 :]
        if ">" in argv:
            argv = argv[: argv.index(">")]
        build_parser().parse_args(join_signed_lists(argv))


def test_check_mode_reports_a_stale_file(tmp_path):
    stale = tmp_path / "commands.md"
    stale.write_text("# old\n")
    cmd = [sys.executable, str(ROOT / "tools/cli_reference.py"), "--check", "--out", str(stale)]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 1 and "out of date" in proc.stderr
    ok = subprocess.run(cmd[:-1] + [str(ROOT / "docs/commands.md")], capture_output=True,
                        text=True, cwd=ROOT, timeout=120)  # fmt: skip
    assert ok.returncode == 0, ok.stderr


def test_usage_width_does_not_follow_the_terminal(monkeypatch):
    tool = _tool()
    monkeypatch.setenv("COLUMNS", "40")
    narrow = tool.reference()
    monkeypatch.setenv("COLUMNS", "200")
    assert tool.reference() == narrow
