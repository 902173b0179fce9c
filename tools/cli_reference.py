"""Write ``docs/commands.md``, the reference of every ``lipstim`` command, from the real parser.

Run from the repository root after changing a command's options or help:

    python tools/cli_reference.py            # rewrite docs/commands.md
    python tools/cli_reference.py --check    # exit 1 if docs/commands.md is out of date

Everything per command comes from ``stimuli.cli.main.build_parser()``: the one-line summary,
the description, the usage, one options table per argument group, the epilog (its examples)
and any text the command adds to its ``--help`` (``degrade`` lists its degradations).  Only
the introduction (exit codes, ``--quiet``, progress bars, ``LIPSTIM_GL``) is written here.
``tests/stimuli/cli/test_cli_reference.py`` regenerates the file in memory and fails when the committed
one differs, so the reference cannot go stale.

The usage lines are formatted at a fixed width (``WIDTH``), not the terminal's, so the output
is the same on every machine; the options tables are built from the parser's actions, not
from argparse's help text, so they do not depend on the Python version's help layout.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "commands.md"
WIDTH = 96  # columns for the usage lines

INTRO = """\
# Command reference

Every `lipstim` command, with its options and examples. This file is generated from the
command's own parser by `tools/cli_reference.py` (`python tools/cli_reference.py` rewrites it;
`tests/stimuli/cli/test_cli_reference.py` fails when it is out of date), so it says exactly what
`lipstim COMMAND --help` says. For walk-throughs see the [README](../README.md),
[designs.md](designs.md) (VCV, McGurk, continuum sets, degradations, trial lists),
[batch.md](batch.md) (whole experiments), [faces.md](faces.md) (faces, rigs, stills) and
[inputs.md](inputs.md) (every input notation).

Run a command as `lipstim COMMAND ...` once set up (`.venv/bin/lipstim`), as
`./run lipstim COMMAND ...` from the repository (which installs what is missing first), or as
`python -m stimuli COMMAND ...`.

## Conventions shared by every command

**Exit status.**

| status | meaning |
|---|---|
| 0 | success |
| 1 | failure: bad input (a file that is missing or malformed, an unknown phoneme, a value out of range), a stimulus that fails validation (`vcv`, `mcgurk`, `continuum`, `review`, `degrade`), a failed stimulus in `batch`, a rig with errors (`check-rig`), or a missing dependency (`doctor`) |
| 2 | usage error: an unknown command or option, a missing required argument, a value that is not one of an option's choices |
| 130 | interrupted (Ctrl-C); every file is written atomically, so nothing half-written is left looking finished |

**Errors** are one line on stderr, saying what is wrong, where (the file, key, line or
option) and how to fix it, with no traceback:

```
lipstim: error: 'x' (position 2 of 'a/x/a') is not a shorthand phoneme; valid: a, b, ch, d, ...
```

A usage error prints the command's usage first and ends with one line
`lipstim COMMAND: error: ... (see --help)`. Commands that write a report (`check-rig`'s
findings, `doctor`'s checks, a set's `validation.txt`) print it and end with one
`lipstim: error:` line on stderr when it fails.

**`--help`** (`-h`) on every command prints its options and examples, as below.

**`--quiet`** (`-q`) turns off progress bars and notes (what was written). It may be given
before or after the command: `lipstim -q demo` and `lipstim demo -q` are the same. Errors are
still printed.

**Progress bars.** The commands that render or re-encode (`say`, `demo`, `render`, `vcv`,
`mcgurk`, `continuum`, `degrade`, `batch`) draw a progress bar on stderr, one per stimulus
being written (frames done of all frames; for `batch`, stimuli done, the rate and the time
left). They are off
with `--quiet` and whenever stderr is not a terminal (a pipe, a log file, a batch job), so
logs stay clean.

**OpenGL.** Rendering is headless: EGL first (Mesa's llvmpipe on a CPU, or a GPU's EGL
driver), OSMesa when EGL cannot start. `--gl egl|osmesa|auto` on a command, or the environment
variable `LIPSTIM_GL=egl|osmesa|auto`, forces one; `--gl` wins over `LIPSTIM_GL`. The backend
and renderer used are in every sidecar, and `lipstim doctor` tries both. A process binds one
platform, so set `LIPSTIM_GL` before starting (docs/setup.md).

**Values.** Frame rates are exact (`30`, `25`, `30000/1001`); sizes are `WIDTHxHEIGHT`,
even; times are in milliseconds (`--lead-in-ms`, `--offsets-ms`). A comma-separated list that
starts with a minus sign is read as a value: `--offsets-ms -100,0,100`.
"""


def subcommands(parser: argparse.ArgumentParser) -> list[tuple[str, str, argparse.ArgumentParser]]:
    """``(name, one-line help, sub-parser)`` for each command, in the parser's order."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help or "" for a in action._choices_actions}
            return [(name, helps.get(name, ""), p) for name, p in action.choices.items()]
    return []


def usage(p: argparse.ArgumentParser) -> str:
    """The command's usage, as ``--help`` prints it, at ``WIDTH`` columns."""
    fmt = argparse.HelpFormatter(prog=p.prog, width=WIDTH)
    fmt.add_usage(p.usage, p._actions, p._mutually_exclusive_groups, prefix="")
    return fmt.format_help().strip("\n")


def metavar(action: argparse.Action) -> str:
    """What follows an option on the command line: ``FILE``, ``{a,b}``, ``[png8]``."""
    if action.nargs == 0:
        return ""
    if action.metavar is not None:
        name = action.metavar if isinstance(action.metavar, str) else " ".join(action.metavar)
    elif action.choices is not None:
        name = "{" + ",".join(map(str, action.choices)) + "}"
    elif action.option_strings:
        name = action.dest.upper()
    else:
        name = action.dest
    if action.nargs == "?":
        return f"[{name}]"
    if action.nargs == "+":
        return f"{name} [{name} ...]"
    if action.nargs == "*":
        return f"[{name} ...]"
    return name


def help_text(action: argparse.Action, prog: str) -> str:
    """The help string with argparse's ``%(...)s`` expanded, as ``--help`` shows it."""
    text = action.help or ""
    if "%" in text:
        params = dict(vars(action), prog=prog)
        if params.get("choices") is not None:
            params["choices"] = ", ".join(map(str, params["choices"]))
        text = text % params
    return " ".join(text.split())


def default_text(action: argparse.Action) -> str:
    if action.required:
        return "(required)"
    d = action.default
    if d is None or d is argparse.SUPPRESS or d is False or d == []:
        return ""
    if isinstance(d, tuple) and len(d) == 2 and all(isinstance(v, int) for v in d):
        return f"`{d[0]}x{d[1]}`"  # --size
    return f"`{d}`"


def cell(text: str) -> str:
    return text.replace("|", "\\|")


def options_tables(p: argparse.ArgumentParser) -> list[str]:
    """One Markdown table per argument group that has arguments, ``--help`` left out."""
    lines: list[str] = []
    for group in p._action_groups:
        actions = [
            a
            for a in group._group_actions
            if not isinstance(a, argparse._HelpAction | argparse._SubParsersAction)
        ]
        if not actions:
            continue
        title = "arguments" if group.title == "positional arguments" else group.title
        lines += ["", f"*{title}*", "", "| option | default | meaning |", "|---|---|---|"]
        for a in actions:
            mv = metavar(a)
            if a.option_strings:
                flag = ", ".join(a.option_strings) + (f" {mv}" if mv else "")
            else:
                flag = mv
            lines.append(
                f"| `{cell(flag)}` | {cell(default_text(a))} | {cell(help_text(a, p.prog))} |"
            )
    return lines


def extra_help(p: argparse.ArgumentParser) -> str:
    """Text a command appends to argparse's help (``degrade``'s list of degradations)."""
    full = p.format_help()
    base = argparse.ArgumentParser.format_help(p)
    return full[len(base) :].strip("\n") if full.startswith(base) else ""


def anchor(name: str) -> str:
    return f"lipstim-{name}"


def section(name: str, summary: str, p: argparse.ArgumentParser) -> list[str]:
    lines = ["", f"## `lipstim {name}`", "", summary[:1].upper() + summary[1:] + "."]
    if p.description:
        lines += ["", " ".join(p.description.split())]
    lines += ["", "```", usage(p), "```"]
    lines += options_tables(p)
    if p.epilog:
        lines += ["", "```", p.epilog.strip("\n"), "```"]
    extra = extra_help(p)
    if extra:
        lines += ["", "```", extra, "```"]
    return lines


def reference(parser: argparse.ArgumentParser | None = None) -> str:
    """The whole of ``docs/commands.md`` as text."""
    if parser is None:
        from stimuli.cli.main import build_parser

        parser = build_parser()
    commands = subcommands(parser)
    lines = INTRO.rstrip("\n").splitlines()
    lines += ["", "## Commands", "", "| command | what it does |", "|---|---|"]
    lines += [f"| [`{n}`](#{anchor(n)}) | {cell(h)} |" for n, h, _ in commands]
    lines += ["", "## `lipstim`", "", "```", usage(parser), "```"]
    lines += options_tables(parser)
    if parser.epilog:
        lines += ["", "```", parser.epilog.strip("\n"), "```"]
    for name, summary, p in commands:
        lines += section(name, summary, p)
    return "\n".join(line.rstrip() for line in lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=OUT, help="where to write (docs/commands.md)")
    ap.add_argument("--check", action="store_true", help="exit 1 if the file is out of date")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    text = reference()
    if args.check:
        current = args.out.read_text(encoding="utf-8") if args.out.is_file() else ""
        if current != text:
            print(f"{args.out} is out of date: run python tools/cli_reference.py", file=sys.stderr)
            return 1
        print(f"{args.out} is up to date")
        return 0
    from stimuli.encode.files import write_atomic

    write_atomic(args.out, text)
    print(f"wrote {args.out} ({len(text.splitlines())} lines)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
