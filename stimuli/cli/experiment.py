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
