"""The ``lipstim`` command line: thin argument parsing over the library.

Exit codes: 0 success, 1 failure (a one-line error on stderr, no traceback), 2 usage error.
"""

from __future__ import annotations

import argparse
import re
import sys

from stimuli.cli import audiovisual, continuum, doctor, experiment, faces, sets, speech
from stimuli.cli.options import version
from visemes.errors import LipstimError

EPILOG = """\
examples:
  lipstim say a/b/a -o out/aba.mp4          render one a/b/a token (+ .json, .tracks.csv, .TextGrid)
  lipstim demo -o demo-out                  render the demo set: aba, ada, aga
  lipstim vcv --consonants b,d,g --vowels a,i,u -o set
                                            a VCV set with trial lists, review pages, validation
  lipstim vcv --consonants b,d,g --vowels a --audio espeak -o spoken
                                            the same, each token timed by its espeak-ng speech
  lipstim mcgurk --visual g --audio b --offsets-ms -100,0,100 -o mcgurk
                                            visual /aga/ with audio /aba/ at three offsets
  lipstim degrade set/*.mp4 --apply blur:sigma=3 -o blurred
                                            degrade videos (blur, bandpass, mosaic, noise, ...)
  lipstim phonemes a/b/a --json             print the timed phonemes
  lipstim tracks a/b/a -o aba.tracks.csv    write the articulatory tracks only
  lipstim render aba.tracks.csv -o aba.mp4  render a tracks file (e.g. an edited one)
  lipstim continuum b d --steps 7 -o aba-ada
                                            a b..d continuum in track space, with trial lists
  lipstim face --list                       the built-in faces (adult_female, adult_male, child)
  lipstim still --face child --phoneme AA -o aa.png
                                            one still of a pose
  lipstim batch --example > design.toml     a commented design file: factors, degradations, audio
  lipstim batch design.toml -o exp-out      render a whole experiment (resumable)
  lipstim review set                        (re)write trial lists, review pages and validation
  lipstim doctor                            check OpenGL, ffmpeg, espeak-ng and packages

Input is the VCV shorthand (a/b/a, aba, a/th/a; vowels a e i o u) or ARPAbet ("AA1 B AA1").
Headless OpenGL: EGL first, OSMesa as fallback; force one with --gl or LIPSTIM_GL=egl|osmesa.
"""


# Options whose value is a comma-separated list that may start with a minus sign
# ("--offsets-ms -100,0,100"): argparse would read "-100,0,100" as an option.
SIGNED_LIST_OPTIONS = ("--offsets-ms",)
_SIGNED_LIST = re.compile(r"^-[0-9.]")


def join_signed_lists(argv: list[str]) -> list[str]:
    """``["--offsets-ms", "-100,0,100"]`` -> ``["--offsets-ms=-100,0,100"]``."""
    out, k = [], 0
    while k < len(argv):
        arg = argv[k]
        if arg in SIGNED_LIST_OPTIONS and k + 1 < len(argv) and _SIGNED_LIST.match(argv[k + 1]):
            out.append(f"{arg}={argv[k + 1]}")
            k += 2
        else:
            out.append(arg)
            k += 1
    return out


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # usage errors: exit 2 with a pointer to --help
        self.print_usage(sys.stderr)
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="lipstim",
        description="Speech and lip-reading stimuli from a Waters (1987) muscle model.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"lipstim {version()}")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress bars or notes")
    # --quiet is accepted after the command too (lipstim demo --quiet).
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument(
        "-q",
        "--quiet",
        action="store_true",
        default=argparse.SUPPRESS,
        help="no progress bars or notes",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    handlers = {}
    for module in (speech, faces, sets, continuum, audiovisual, experiment, doctor):
        handlers.update(module.add_parsers(sub, common))
    parser.set_defaults(handlers=handlers)
    return parser


def command_parser(parser: argparse.ArgumentParser, name: str | None) -> argparse.ArgumentParser:
    """The sub-parser of command ``name`` (the top-level parser for None)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction) and name in action.choices:
            return action.choices[name]
    return parser


def printable(text: str) -> str:
    """``text`` with control characters (ESC, BEL, CR, newlines ... from an input string or
    a TextGrid label) written as escapes, so an error stays one line and cannot drive the
    terminal."""
    return "".join(ch if ch.isprintable() or ch == " " else repr(ch)[1:-1] for ch in text)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args, extra = parser.parse_known_args(
        join_signed_lists(sys.argv[1:] if argv is None else list(argv))
    )
    if extra:  # name the command whose options these are not, with its usage
        command_parser(parser, args.command).error(f"unrecognized arguments: {' '.join(extra)}")
    if args.command is None:
        parser.print_help()
        return 2
    try:
        return args.handlers[args.command](args)
    except LipstimError as exc:
        print(f"lipstim: error: {printable(str(exc))}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("lipstim: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:  # disk full, permission denied ...: one line, where and why
        where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
        print(f"lipstim: error: {printable(f'{exc.strerror or exc}{where}')}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
