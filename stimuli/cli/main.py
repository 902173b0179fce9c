"""The ``lipstim`` command line: thin argument parsing over the library.

Exit codes: 0 success, 1 failure (a one-line error on stderr, no traceback), 2 usage error.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from visemes.errors import LipstimError

EPILOG = """\
examples:
  lipstim say a/b/a -o out/aba.mp4          render one a/b/a token (+ .json, .tracks.csv, .TextGrid)
  lipstim demo -o demo-out                  render the demo set: aba, ada, aga
  lipstim phonemes a/b/a --json             print the timed phonemes
  lipstim tracks a/b/a -o aba.tracks.csv    write the articulatory tracks only
  lipstim doctor                            check OpenGL, ffmpeg, espeak-ng and packages

Input is the VCV shorthand (a/b/a, aba, a/th/a; vowels a e i o u) or ARPAbet ("AA1 B AA1").
Headless OpenGL: EGL first, OSMesa as fallback; force one with --gl or LIPSTIM_GL=egl|osmesa.
"""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # usage errors: exit 2 with a pointer to --help
        self.print_usage(sys.stderr)
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not WIDTHxHEIGHT, e.g. 640x480") from None
    return w, h


def _render_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("rendering")
    g.add_argument(
        "--fps", default="30", help="frame rate, exact: 25, 30, 30000/1001, 50, 60 (default 30)"
    )
    g.add_argument(
        "--size", type=_size, default=(640, 480), help="WIDTHxHEIGHT, even (default 640x480)"
    )
    g.add_argument(
        "--view", default="front", help="front, three-quarter, profile or mouth (default front)"
    )
    g.add_argument("--rate", type=float, default=1.0, help="speaking rate factor (default 1.0)")
    g.add_argument(
        "--crf", type=int, default=18, help="H.264 quality, 0..51, lower is better (default 18)"
    )
    g.add_argument(
        "--gl",
        choices=("auto", "egl", "osmesa"),
        default=None,
        help="OpenGL platform (default: $LIPSTIM_GL or auto)",
    )
    g.add_argument("--frames", action="store_true", help="also write every frame as an sRGB PNG")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="lipstim",
        description="Speech and lip-reading stimuli from a Waters (1987) muscle model.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"lipstim {_version()}")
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

    p = sub.add_parser(
        "say",
        parents=[common],
        help="render one utterance to video",
        description="Render one utterance: video plus sidecar JSON, tracks CSV and TextGrid.",
        epilog="example:\n  lipstim say a/b/a -o out/aba.mp4\n  lipstim say 'AA1 M AA1' --fps 30000/1001 -o out/ama.mp4",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("input", help="VCV shorthand (a/b/a) or ARPAbet ('AA1 B AA1')")
    p.add_argument("-o", "--output", required=True, type=Path, help="output video, .mp4")
    _render_options(p)

    p = sub.add_parser(
        "demo",
        parents=[common],
        help="render the default a/b/a demo set",
        description="Render the demo set /aba/ /ada/ /aga/ with the built-in face.",
        epilog="example:\n  lipstim demo -o demo-out",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "-o", "--output", type=Path, default=Path("demo-out"), help="folder (default demo-out)"
    )
    p.add_argument(
        "--consonants", default="b,d,g", help="comma-separated shorthand consonants (default b,d,g)"
    )
    p.add_argument("--vowels", default="a", help="comma-separated shorthand vowels (default a)")
    _render_options(p)

    p = sub.add_parser(
        "phonemes",
        parents=[common],
        help="print timed phonemes",
        description="Print the timed phoneme segments of an input.",
        epilog="example:\n  lipstim phonemes a/b/a --json",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("input")
    p.add_argument("--json", action="store_true", help="print JSON objects with symbol, start, end")
    p.add_argument("--rate", type=float, default=1.0)

    p = sub.add_parser(
        "tracks",
        parents=[common],
        help="write articulatory tracks (CSV)",
        description="Compute the muscle and jaw tracks of an input and write them as CSV.",
        epilog="example:\n  lipstim tracks a/b/a -o aba.tracks.csv --fps 30000/1001",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("input")
    p.add_argument("-o", "--output", required=True, type=Path)
    p.add_argument("--fps", default="30")
    p.add_argument("--rate", type=float, default=1.0)
    p.add_argument(
        "--method", default="waters-parke", help="blending method (default waters-parke)"
    )

    p = sub.add_parser(
        "batch",
        parents=[common],
        help="render a whole experiment from a design file",
        description="Render every stimulus of a design file (factors x levels, fixed settings, "
        "exclusions, naming) into one folder.  Finished stimuli whose inputs are unchanged are "
        "skipped, so an interrupted run resumes; a failing stimulus does not stop the others. "
        "Ends with a summary and DIR/batch-report.json; exit status 1 if any stimulus failed.",
        epilog="examples:\n"
        "  lipstim batch --example > design.toml      a commented example design\n"
        "  lipstim batch design.toml --dry-run         list the stimuli and their ids\n"
        "  lipstim batch design.toml -o exp-out        render locally, one worker per core\n"
        "  lipstim batch design.toml -o exp-out --workers 2\n"
        "  lipstim batch design.toml -o exp-out --dask local:4\n"
        "  lipstim batch design.toml -o exp-out --dask tcp://10.0.0.5:8786\n"
        "see docs/batch.md",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("design", nargs="?", type=Path, help="the design file (.toml)")
    p.add_argument("-o", "--output", type=Path, help="output folder (required unless --dry-run)")
    p.add_argument(
        "--example", action="store_true", help="print a complete, commented example design"
    )
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="list the expanded stimuli with their ids (and, with -o, which are finished)",
    )
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers", type=int, help="local worker processes (default: one per CPU core)"
    )
    where.add_argument(
        "--dask",
        metavar="ADDRESS",
        help="run on a Dask cluster: a scheduler address (tcp://HOST:PORT) or local:N",
    )
    p.add_argument(
        "--force", action="store_true", help="render every stimulus again, even finished ones"
    )
    p.add_argument(
        "--gl",
        choices=("auto", "egl", "osmesa"),
        default=None,
        help="OpenGL platform (default: $LIPSTIM_GL or auto)",
    )
    p.set_defaults(batch_parser=p)

    sub.add_parser(
        "doctor",
        parents=[common],
        help="check the installation",
        description="Report the OpenGL backends and renderer, ffmpeg and its encoder, espeak-ng "
        "and the key package versions, and say how to fix what is missing.",
        epilog="example:\n  lipstim doctor\n  LIPSTIM_GL=osmesa lipstim doctor",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    return parser


def _version() -> str:
    from importlib import metadata

    try:
        return metadata.version("lipstim")
    except metadata.PackageNotFoundError:
        return "unknown"


def _settings(args):
    from stimuli.designs.stimulus import Settings

    return Settings(
        fps=args.fps,
        size=args.size,
        view=args.view,
        rate=args.rate,
        crf=args.crf,
        gl=args.gl,
        frames=args.frames,
    )


def _progress(quiet: bool):
    """A frame-progress callback drawing a tqdm bar on a terminal, else None."""
    if quiet or not sys.stderr.isatty():
        return None, lambda: None
    from tqdm import tqdm

    bars = {}

    def update(name, done, total):
        bar = bars.get(name)
        if bar is None:
            bar = bars[name] = tqdm(
                total=total, desc=name, unit="frame", leave=True, file=sys.stderr
            )
        bar.update(done - bar.n)

    def close():
        for bar in bars.values():
            bar.close()

    return update, close


def _say(args) -> int:
    from stimuli.batch.local import run_jobs
    from stimuli.designs.vcv import Job

    update, close = _progress(args.quiet)
    try:
        (sidecar,) = run_jobs([Job(args.input, args.output)], _settings(args), on_frame=update)
    finally:
        close()
    if not args.quiet:
        stem = args.output.with_suffix("")
        print(f"wrote {args.output} ({sidecar['frame_count']} frames at {sidecar['fps']} fps)")
        print(f"      {stem}.json, {stem}.tracks.csv, {stem}.TextGrid")
    return 0


def _demo(args) -> int:
    from stimuli.batch.local import run_jobs
    from stimuli.designs.vcv import vcv_jobs

    jobs = vcv_jobs(args.consonants.split(","), args.vowels.split(","), args.output)
    update, close = _progress(args.quiet)
    try:
        sidecars = run_jobs(jobs, _settings(args), on_frame=update)
    finally:
        close()
    if not args.quiet:
        print(f"demo set written to {args.output.resolve()}/")
        for job, sc in zip(jobs, sidecars, strict=True):
            print(
                f"  {job.out.name}  {sc['frame_count']} frames, {sc['fps']} fps, "
                f"{sc['render']['backend']} ({sc['render']['gl_renderer']})"
            )
    return 0


def _phonemes(args) -> int:
    from visemes.parse import segments_from_input

    segments = segments_from_input(args.input, rate=args.rate)
    if args.json:
        print(json.dumps([s.as_dict() for s in segments], indent=1))
    else:
        for s in segments:
            print(f"{s.label:<5} {s.start:9.6f} {s.end:9.6f}")
    return 0


def _tracks(args) -> int:
    from coarticulation.blending import make_tracks
    from stimuli.encode.files import write_atomic
    from visemes.parse import segments_from_input

    tracks = make_tracks(
        segments_from_input(args.input, rate=args.rate), fps=args.fps, method=args.method
    )
    write_atomic(args.output, tracks.to_csv())
    if not args.quiet:
        print(f"wrote {args.output} ({tracks.n_frames} frames, {len(tracks.channels)} channels)")
    return 0


def _batch(args) -> int:
    from stimuli.batch.design import example_design, load_design

    if args.example:
        sys.stdout.write(example_design())
        return 0
    if args.design is None:
        args.batch_parser.error("give a design file (or --example to print one)")
    if args.output is None and not args.dry_run:
        args.batch_parser.error("give the output folder with -o DIR (or use --dry-run)")
    design = load_design(args.design)
    if args.dry_run:
        from stimuli.batch.run import finished_flags, plan_lines

        flags = finished_flags(design, args.output) if args.output else None
        print("\n".join(plan_lines(design, flags)))
        return 0
    from stimuli.batch.run import run_batch

    report = run_batch(
        design,
        args.output,
        workers=args.workers,
        dask=args.dask,
        gl=args.gl,
        force=args.force,
        quiet=args.quiet,
    )
    if not report["ok"]:
        for o in report["stimuli"]:
            if o["status"] == "failed":
                print(f"lipstim: error: {o['id']}: {o.get('error')}", file=sys.stderr)
        if report["trial_lists"].startswith("failed"):
            print(f"lipstim: error: trial lists {report['trial_lists']}", file=sys.stderr)
        return 1
    return 0


def _doctor(args) -> int:
    from stimuli.cli.doctor import run_doctor

    return run_doctor(print)


COMMANDS = {
    "say": _say,
    "demo": _demo,
    "phonemes": _phonemes,
    "tracks": _tracks,
    "batch": _batch,
    "doctor": _doctor,
}


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        return COMMANDS[args.command](args)
    except LipstimError as exc:
        print(f"lipstim: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("lipstim: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:  # disk full, permission denied ...: one line, where and why
        where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
        print(f"lipstim: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
