"""The stimulus-set commands: ``vcv`` (a VCV set), ``degrade`` (degraded copies of videos)
and ``review`` (trial lists, review pages and validation for a folder)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from stimuli.cli.options import (
    check_lists,
    list_options,
    progress,
    render_options,
    run_set,
    runner_options,
    settings,
    speech_source_options,
)
from visemes.errors import LipstimError


def add_parsers(sub, common) -> dict:
    """Add ``vcv``, ``degrade`` and ``review`` to ``sub``; return name -> handler."""
    p = sub.add_parser(
        "vcv",
        parents=[common],
        help="render a VCV set with trial lists, review pages and validation",
        description="Render every vowel-consonant-vowel token (aba, ada, ... in each vowel "
        "context) into one folder,\nthen write the trial lists (conditions.csv for PsychoPy, "
        "timeline.json for jsPsych, stimuli.csv),\ncontact sheets and track plots (review/), "
        "index.html and the validation report (validation.txt).\nExit status 1 if a stimulus "
        "fails validation (all files are still written).",
        epilog="examples:\n"
        "  lipstim vcv --consonants b,d,g --vowels a,i,u -o set\n"
        "  lipstim vcv --consonants b,d --vowels a --repetitions 3 --jitter 7 --lists 6 -o set\n"
        "  lipstim vcv --consonants b,v,th,d,g --vowels a --view mouth --size 320x240 -o mouth\n"
        "  lipstim vcv --consonants b,d,g --vowels a --audio espeak -o spoken\n"
        "  lipstim vcv --consonants b,d --vowels a --audio recording --recordings rec/ -o rec-set\n"
        "  lipstim vcv --consonants f,th,w --vowels a --size 160x120 -o set --force\n"
        "\nnames: aba.mp4, or a-b-a_r1.mp4 ... with --repetitions > 1 (identical copies unless "
        "--jitter).\n"
        "--audio espeak|mbrola|recording: each token is timed by its own speech (stops by their "
        "acoustic\nclosure and burst) and the speech is muxed, so lips and sound agree.\n"
        "rerunning the same command renders only the tokens not finished yet (an interrupted "
        "run resumes);\n--force renders them all again.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("-o", "--output", required=True, type=Path, help="folder for the set")
    p.add_argument(
        "--consonants", default="b,d,g", help="comma-separated shorthand consonants (default b,d,g)"
    )
    p.add_argument(
        "--vowels", default="a,i,u", help="comma-separated shorthand vowels (default a,i,u)"
    )
    p.add_argument(
        "--repetitions", type=int, default=1, help="tokens per consonant x vowel (default 1)"
    )
    p.add_argument(
        "--jitter",
        type=int,
        default=None,
        metavar="SEED",
        help="vary each token's speaking rate by up to +-5%% (seeded, recorded in the sidecar)",
    )
    list_options(p)
    runner_options(p, "token")
    render_options(p)
    speech_source_options(
        p, "--audio", "audio_source", ("none", "espeak", "mbrola", "recording"), "none"
    )

    p = sub.add_parser(
        "degrade",
        parents=[common],
        help="degrade stimulus videos (blur, band-pass, mosaic, noise, masks, inversion)",
        description="Apply degradations, in order, to each video, in linear light, and write "
        "the results into\na folder under the same names, with sidecars that record every "
        "parameter; then trial lists,\nvalidation and review pages for that folder.  The "
        "degradations and their parameters are listed\nat the end.",
        epilog="examples:\n"
        "  lipstim degrade set/aba.mp4 --apply blur:sigma=3 -o blurred\n"
        "  lipstim degrade set/*.mp4 --apply bandpass:low=4,high=16 -o band\n"
        "  lipstim degrade set/*.mp4 --apply oval --apply noise:sigma=0.05,seed=1 -o mouth\n"
        "  lipstim degrade set/*.mp4 --equalise -o equalised\n"
        "  lipstim degrade set/*.mp4 --from degradations.toml -o degraded",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("videos", nargs="+", type=Path, help="input .mp4 files")
    p.add_argument("-o", "--output", required=True, type=Path, help="output folder")
    p.add_argument(
        "--apply",
        action="append",
        default=[],
        metavar="SPEC",
        help="a degradation, NAME:KEY=VALUE,... (repeat for a chain)",
    )
    p.add_argument(
        "--from",
        dest="from_file",
        type=Path,
        help="a TOML file of [[degradation]] tables, applied before any --apply",
    )
    p.add_argument(
        "--equalise",
        action="store_true",
        help="finally match mean luminance and RMS contrast across the videos",
    )
    p.add_argument(
        "--equalise-target",
        metavar="MEAN,RMS",
        help="targets for --equalise: mean relative luminance and RMS contrast "
        "(default: the set's averages)",
    )
    p.add_argument(
        "--equalise-per",
        choices=("stimulus", "frame"),
        default="stimulus",
        help="one mapping per video (default; keeps its changes over time) or per frame",
    )
    p.add_argument("--condition", help="condition label for the trial lists (default: the names)")
    p.add_argument(
        "--no-review",
        action="store_true",
        help="skip trial lists, validation and review pages in the output folder",
    )
    # The degradations table is read only when this help is shown.
    p.format_help = lambda p=p: (
        argparse.ArgumentParser.format_help(p) + "\ndegradations:\n" + _degradations_help() + "\n"
    )

    p = sub.add_parser(
        "review",
        parents=[common],
        help="(re)write trial lists, review pages and validation for a folder of stimuli",
        description="For every stimulus sidecar in a folder: trial lists, validation report, "
        "contact sheets,\ntrack plots and index.html.",
        epilog="example:\n  lipstim review set --lists 6",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("folder", type=Path)
    list_options(p)
    return {"vcv": _vcv, "degrade": _degrade, "review": _review}


def _degradations_help() -> str:
    try:
        from stimuli.designs.video.degrade_specs import describe

        return describe()
    except LipstimError as exc:
        return f"  (the degradations table cannot be read: {exc})"


def _vcv(args) -> int:
    from stimuli.batch.sets import vcv_specs
    from stimuli.designs.sets.vcv_set import plan_vcv_set

    check_lists(args)
    source = speech_source(args.audio_source, args.voice, args.recordings)
    tokens = plan_vcv_set(args.consonants, args.vowels, args.output, args.repetitions, args.jitter)
    run = run_set(vcv_specs(tokens, settings(args), source), args.output, args)
    return finish_folder(args, [t.out.with_suffix(".json") for t in tokens], run)


def finish_folder(args, paths, run, before=(), after=()) -> int:
    """A set command's end, after the runner: trial lists, validation and review pages for
    ``paths`` (sidecars) in ``args.output``, the summary (``before`` and ``after`` lines
    around it) unless ``--quiet``; returns the exit status."""
    from stimuli.designs.sets.vcv_set import finish_set

    report = finish_set(args.output, paths, lists=args.lists, seed=args.list_seed)
    if not args.quiet:
        for line in before:
            print(line)
        set_summary(args.output, len(paths), report, kept=run.count("skipped"))
        for line in after:
            print(line)
    return validation_status(args.output, report)


def speech_source(name: str, voice, recordings):
    """The checked speech source of a set command (None for ``none``)."""
    if name == "none":
        if voice is not None:
            raise LipstimError("--voice needs --audio espeak or --audio mbrola")
        if recordings is not None:
            raise LipstimError("--recordings needs --audio recording")
        return None
    from stimuli.designs.speech.speech_audio import audio_source

    return audio_source(name, voice, recordings)


def validation_status(folder: Path, report: dict) -> int:
    """Exit status 1, with one line on stderr, if a stimulus fails validation."""
    failed = report["summary"]["fail"]
    if failed:
        print(
            f"lipstim: error: {failed} stimuli fail validation; see {folder / 'validation.txt'}",
            file=sys.stderr,
        )
        return 1
    return 0


def set_summary(folder: Path, n: int, report: dict, kept: int | None = None) -> None:
    v = report["summary"]
    print(f"{n} stimuli in {folder.resolve()}/")
    if kept:
        print(
            f"  rendered {n - kept}, kept {kept} already rendered with the same settings, inputs "
            "and software (--force renders them again)"
        )
    print("  trial lists: conditions.csv, timeline.json, stimuli.csv")
    print("  review: index.html, review/*.contact.png, *.tracks.png, *.measures.csv")
    print(
        f"  validation: {v['pass']} pass, {v['warning']} with warnings, {v['fail']} fail "
        "(validation.txt)"
    )


def _degrade(args) -> int:
    from stimuli.designs.video.degrade_specs import load_specs, parse_spec

    specs = (load_specs(args.from_file) if args.from_file else []) + [
        parse_spec(s) for s in args.apply
    ]
    if not specs and not args.equalise:
        raise LipstimError("nothing to apply; give --apply SPEC, --from FILE or --equalise")
    for v in args.videos:
        if not v.is_file():
            raise LipstimError(f"no video {v}")
    if len({v.name for v in args.videos}) != len(args.videos):
        raise LipstimError("two input videos share a file name; degrade them into two folders")
    outs = [args.output / v.name for v in args.videos]
    update, close = progress(args.quiet)
    try:
        _degrade_videos(args, specs, outs, update)
    finally:
        close()
    if not args.no_review:
        return _review_folder(args.output, outs, 0, 0, args.quiet)
    if not args.quiet:
        print(f"{len(outs)} videos written to {args.output.resolve()}/")
    return 0


def _degrade_videos(args, specs, outs, update) -> None:
    from stimuli.designs.video.degrade_video import degrade_video, equalise_set

    if args.equalise:
        target = (None, None)
        if args.equalise_target:
            target = _equalise_target(args.equalise_target)
        equalise_set(
            args.videos,
            args.output,
            before=specs,
            target_mean=target[0],
            target_rms=target[1],
            per=args.equalise_per,
            condition=args.condition,
            progress=update,
        )
    else:
        for v, out in zip(args.videos, outs, strict=True):
            bar = (lambda d, t, name=v.name: update(name, d, t)) if update else None
            degrade_video(v, out, specs, condition=args.condition, progress=bar)


def _equalise_target(text: str) -> tuple[float, float]:
    problem = LipstimError(
        f"--equalise-target '{text}': write MEAN,RMS, e.g. 0.2,0.35 "
        "(mean relative luminance in (0, 1], RMS contrast >= 0)"
    )
    try:
        mean, rms = (float(v) for v in text.split(","))
    except ValueError:
        raise problem from None
    if not (0 < mean <= 1 and rms >= 0):
        raise problem
    return mean, rms


def _review_folder(folder: Path, videos, lists: int, seed: int, quiet: bool) -> int:
    from stimuli.designs.quality.trials import find_sidecars
    from stimuli.designs.sets.vcv_set import finish_set

    paths = find_sidecars(folder)
    if videos is not None:
        wanted = {v.with_suffix(".json").name for v in videos}
        paths = [p for p in paths if p.name in wanted]
    if not paths:
        raise LipstimError(f"no stimulus sidecars (*.json) in {folder}; render a set first")
    report = finish_set(folder, paths, lists=lists, seed=seed)
    if not quiet:
        set_summary(folder, len(paths), report)
    return validation_status(folder, report)


def _review(args) -> int:
    check_lists(args)
    return _review_folder(args.folder, None, args.lists, args.list_seed, args.quiet)
