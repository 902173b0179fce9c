"""The ``batch`` command: render a whole experiment from a design file (docs/batch.md)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def add_parsers(sub, common) -> dict:
    """Add ``batch`` to ``sub``; return name -> handler."""
    p = sub.add_parser(
        "batch",
        parents=[common],
        help="render a whole experiment from a design file",
        description="Render every stimulus of a design file (factors x levels, fixed settings, "
        "exclusions, naming) into one folder.  Finished stimuli whose inputs are unchanged are "
        "skipped, so an interrupted run resumes; a failing stimulus does not stop the others. "
        "Ends with a summary and DIR/batch-report.json; exit status 1 if any stimulus failed.  "
        "A design may cross any factors, including degradation levels (each stimulus is "
        "rendered once and degraded per level), audio-video offsets of your WAV files or of "
        "synthesised speech (espeak-ng, MBROLA, recordings), continuum steps and McGurk "
        "pairs, and write WebM, frames in every format, audio and trial lists.",
        epilog="examples:\n"
        "  lipstim batch --example > design.toml      a commented example design\n"
        "  lipstim batch design.toml --dry-run         list the stimuli and their ids\n"
        "  lipstim batch design.toml -o exp-out        render locally, one worker per core\n"
        "  lipstim batch design.toml -o exp-out --workers 2\n"
        "  lipstim batch design.toml -o exp-out --dask local:4\n"
        "  lipstim batch design.toml -o exp-out --dask tcp://10.0.0.5:8786\n"
        "a design with degradations and audio (see docs/batch.md):\n"
        '  [factors]  consonant = ["b", "d"]   degradation = ["none", "blur3"]\n'
        "             audio_offset_ms = [-200, 0, 200]\n"
        '  [degradations]  blur3 = ["blur:sigma=3"]\n'
        '  [settings]  audio = "wav/{vcv}.wav"   lead_in_ms = 300\n'
        '  [outputs]  webm = true   frames = "png16"   trial_lists = { lists = 4 }\n'
        "a continuum, every step of /aba/ to /ada/ from the front and in profile:\n"
        '  [continuum]  from = "b"   to = "d"   steps = 7   spacing = "linear"\n'
        '  [factors]  step = "all"   view = ["front", "profile"]\n'
        "McGurk pairs with espeak-ng speech at three offsets:\n"
        '  [factors]  visual_consonant = ["b", "g"]   audio_consonant = ["b"]\n'
        "             audio_offset_ms = [-100, 0, 100]\n"
        '  [settings]  audio = "espeak"\n'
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
        help="check the design as a run would (every file it names opened, every stimulus "
        "planned), then list the expanded stimuli with their ids (and, with -o, which are "
        "finished); renders nothing",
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
    return {"batch": _batch}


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
        from stimuli.batch.runner import check_specs

        check_specs(design.stimuli)  # the files it names are opened as the real run opens them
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
