"""The speech commands: ``say`` (one utterance to video), ``demo``, ``phonemes`` (timed
segments) and ``tracks`` (articulatory tracks, measures, plot, TextGrid)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from coarticulation.timebase import DEFAULT_FPS
from stimuli.cli.options import (
    audio_options,
    face_option,
    method_option,
    render_options,
    run_set,
    runner_options,
    settings,
)
from visemes.errors import LipstimError


def _reading_options(g, timing_help: str) -> None:
    """``--notation``, ``--g2p`` and ``--timing``: how an input is read and timed."""
    g.add_argument(
        "--notation",
        choices=("auto", "shorthand", "arpabet", "ipa", "text"),
        default="auto",
        help="how to read INPUT (default: auto, see docs/inputs.md)",
    )
    g.add_argument(
        "--g2p",
        choices=("cmudict", "espeak"),
        default="cmudict",
        help="words to phonemes: CMUdict (default) or espeak-ng's letter-to-sound rules",
    )
    g.add_argument("--timing", choices=("default", "espeak"), default="default", help=timing_help)


def _textgrid_tier_options(g) -> None:
    """``--tier``, ``--word-tier`` and ``--spn``: how a TextGrid's tiers are read."""
    g.add_argument("--tier", help="the TextGrid's phone tier (default: phones)")
    g.add_argument("--word-tier", help="the TextGrid's word tier (default: words)")
    g.add_argument(
        "--spn",
        choices=("error", "silence"),
        default=None,
        help="TextGrid 'spn' (spoken noise) intervals: error (default) or silence",
    )


def _timed_segments(args):
    """The input's timed segments as the shared reading and TextGrid options ask
    (:func:`visemes.parse.timed_segments`); espeak-ng's voice defaults to en-us."""
    from visemes.parse import timed_segments

    return timed_segments(
        args.input,
        rate=args.rate,
        g2p=args.g2p,
        notation=args.notation,
        timing=args.timing,
        voice=args.voice or "en-us",
        textgrid=args.textgrid,
        tier=args.tier,
        word_tier=args.word_tier,
        spn=args.spn or "error",
        segments_file=args.segments,
    )


def add_parsers(sub, common) -> dict:
    """Add ``say``, ``demo``, ``phonemes`` and ``tracks`` to ``sub``; return name -> handler."""
    p = sub.add_parser(
        "say",
        parents=[common],
        help="render one utterance to video",
        description="Render one utterance: video plus sidecar JSON, tracks CSV and TextGrid.\n"
        "The input is read as `lipstim phonemes` reads it (shorthand, ARPAbet, IPA, text), and\n"
        "timed by the default model, by espeak-ng (which also gives the audio), by a forced\n"
        "aligner's TextGrid (--audio FILE.wav: the recording it aligns) or a segment list.\n"
        "With audio, stops are timed by their acoustic closure and burst (docs/inputs.md).",
        epilog="examples:\n  lipstim say a/b/a -o out/aba.mp4\n"
        "  lipstim say 'AA1 M AA1' --fps 30000/1001 -o out/ama.mp4\n"
        "  lipstim say a/b/a -o out/aba.mp4 --audio aba.wav --audio-offset-ms -40 --webm\n"
        "  lipstim say a/b/a -o out/aba.mp4 --frames exr-half --antialias msaa4\n"
        "  lipstim say a/b/a --timing espeak -o out/aba.mp4          espeak-ng's speech and timing\n"
        "  lipstim say 'hello world' --g2p espeak --timing espeak -o out/hello.mp4\n"
        "  lipstim say --textgrid aligned/utt1.TextGrid --audio utt1.wav -o out/utt1.mp4",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "input",
        nargs="?",
        help="a/b/a, 'AA1 B AA1', 'ˈspiːtʃ' or text (omit with --textgrid or --segments)",
    )
    p.add_argument("-o", "--output", required=True, type=Path, help="output video, .mp4")
    g = p.add_argument_group("input and timing (as for lipstim phonemes)")
    _reading_options(
        g, "default duration model, or espeak-ng's timing, whose speech becomes the audio"
    )
    g.add_argument("--voice", default=None, help="espeak-ng voice (en-us; MBROLA: mb-us1)")
    g.add_argument(
        "--textgrid", type=Path, help="timing from a Praat TextGrid (with --audio: its recording)"
    )
    _textgrid_tier_options(g)
    g.add_argument("--segments", type=Path, help="timing from a CSV or JSON segment list")
    render_options(p)
    audio_options(p)
    runner_options(p, "video", workers=False)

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
    render_options(p)
    runner_options(p, "token")

    p = sub.add_parser(
        "phonemes",
        parents=[common],
        help="print timed phonemes",
        description="Print the timed phoneme segments of an input: VCV shorthand, ARPAbet,\n"
        "IPA or English text (timed by the default model or by espeak-ng), a forced\n"
        "aligner's TextGrid, or a segment list.  See docs/inputs.md.",
        epilog=PHONEMES_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "input", nargs="?", help="a/b/a, 'AA1 B AA1', 'ˈspiːtʃ' or text (omit with --textgrid)"
    )
    p.add_argument(
        "--json", action="store_true", help="print JSON objects with symbol, start, end, word"
    )
    p.add_argument("--rate", type=float, default=1.0, help="speaking rate factor (default 1.0)")
    p.add_argument("--ipa", action="store_true", help="symbols in IPA instead of ARPAbet")
    _reading_options(p, "default duration model, or espeak-ng's own timing (with audio)")
    p.add_argument("--voice", default="en-us", help="espeak-ng voice (en-us; MBROLA: mb-us1)")
    p.add_argument("--audio", type=Path, help="with --timing espeak: write the speech as WAV")
    p.add_argument("--textgrid", type=Path, help="read the timing from a Praat TextGrid")
    _textgrid_tier_options(p)
    p.add_argument("--segments", type=Path, help="read the timing from a CSV or JSON list")
    p.add_argument(
        "--visemes",
        choices=("mpeg4", "preston-blair", "rhubarb"),
        help="print visemes of this inventory instead of phonemes",
    )

    p = sub.add_parser(
        "tracks",
        parents=[common],
        help="write articulatory tracks (CSV or JSON), measures and a plot",
        description="Compute the muscle and jaw tracks of an input (context rules, then a "
        "blending method) and write them as CSV (or JSON, by the -o suffix).  Optionally pose "
        "the default face at every frame and write what it measures, plot the tracks over the "
        "phonemes, and write a Praat TextGrid (phones and events tiers).",
        epilog="examples:\n"
        "  lipstim tracks a/b/a -o aba.tracks.csv --fps 30000/1001\n"
        "  lipstim tracks a/k/u -o aku.csv --measures aku.measures.csv --plot aku.png\n"
        "  lipstim tracks a/b/a -o aba.json --method cohen-massaro-1993 --rate 1.5\n"
        "\nmethods: waters-parke (default; keyframes with Parke's cosine ease),\n"
        "         cohen-massaro-1993 (dominance functions)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("input", help="VCV shorthand (a/b/a) or ARPAbet ('AA1 B AA1')")
    p.add_argument(
        "-o",
        "--output",
        required=True,
        type=Path,
        help="tracks file: .csv (one row per frame) or .json",
    )
    p.add_argument(
        "--measures",
        type=Path,
        help="also pose the face (--face) per frame and write its measures (CSV): time, "
        "phoneme, lip_aperture_mm, lip_width_mm, lip_protrusion_mm, jaw_deg, incisor_gap_mm",
    )
    p.add_argument("--plot", type=Path, help="also write a PNG of the tracks over the phonemes")
    p.add_argument("--textgrid", type=Path, help="also write a Praat TextGrid (phones, events)")
    method_option(p)
    face_option(p)  # the face --measures poses
    p.add_argument("--rules", default="rules", help="context rule table, by name or path (.toml)")
    p.add_argument(
        "--fps",
        default=DEFAULT_FPS,
        help=f"frame rate, exact: 25, 30, 30000/1001 (default {DEFAULT_FPS})",
    )
    p.add_argument(
        "--rate", type=float, default=1.0, help="speaking rate factor, 0.25..4 (default 1.0)"
    )
    return {"say": _say, "demo": _demo, "phonemes": _phonemes, "tracks": _tracks}


def _plain_say(args) -> bool:
    """True when ``say`` needs none of the timing options (today's path: the input is timed
    by the default model inside the renderer)."""
    return (
        args.timing == "default"
        and args.g2p == "cmudict"
        and args.notation == "auto"
        and args.voice is None
        and args.textgrid is None
        and args.segments is None
    )


def _say(args) -> int:
    from stimuli.batch.sets import utterance_spec

    _check_timing_flags(args)
    if _plain_say(args):
        spec = utterance_spec(args.input, args.output, settings(args))
    else:
        recipe = _timed_recipe(args)
        spec = utterance_spec(recipe.label, args.output, settings(args), recipe=recipe)
    kept = run_set([spec], args.output.parent, args).count("skipped") == 1
    sidecar = json.loads(args.output.with_suffix(".json").read_text(encoding="utf-8"))
    if not args.quiet:
        stem = args.output.with_suffix("")
        again = " (kept: already rendered; --force renders it again)" if kept else ""
        frames = f"{sidecar['frame_count']} frames at {sidecar['fps']} fps"
        print(f"wrote {args.output} ({frames}){again}")
        print(f"      {stem}.json, {stem}.tracks.csv, {stem}.TextGrid")
        files = sidecar["files"]
        if "webm" in files:
            print(f"      {stem}.webm")
        if "frames" in sidecar:
            frames = sidecar["frames"]
            print(f"      {frames['count']} frames in {stem.parent / frames['folder']}/")
    return 0


def _check_tier_flags(args) -> None:
    """``--tier``, ``--word-tier`` and ``--spn`` are for a TextGrid only."""
    for flag, value in (
        ("--tier", args.tier),
        ("--word-tier", args.word_tier),
        ("--spn", args.spn),
    ):
        if value is not None and args.textgrid is None:
            raise LipstimError(f"{flag} applies to --textgrid FILE only")


def _check_timing_flags(args) -> None:
    if args.input is None and args.textgrid is None and args.segments is None:
        raise LipstimError("give INPUT (e.g. a/b/a), --textgrid FILE or --segments FILE")
    _check_tier_flags(args)
    if args.timing == "espeak" and args.audio is not None:
        raise LipstimError(
            "--timing espeak makes its own audio; drop --audio FILE.wav (or use --timing "
            "default to mux a WAV)"
        )
    if args.voice is not None and "espeak" not in (args.timing, args.g2p):
        raise LipstimError("--voice needs --timing espeak or --g2p espeak")


def _timed_recipe(args):
    """``say`` with the timing options: segments from :func:`visemes.parse.timed_segments`
    and the audio they came with (espeak-ng's, or ``--audio``), as a
    :class:`~stimuli.batch.recipes.Timed` recipe."""
    from stimuli.batch.recipes import Timed
    from stimuli.designs.speech.speech_audio import retime_stops, retimed_record
    from stimuli.encode.audio import Audio, read_wav
    from stimuli.encode.files import sha256

    timed = _timed_segments(args)
    timing = {"source": timed.source, "g2p": args.g2p, "notation": args.notation}
    audio, audio_record = None, None
    if timed.audio is not None:
        from visemes.espeak import espeak_version

        audio = Audio(timed.audio, int(timed.sample_rate))
        timing.update(voice=args.voice or "en-us", espeak_version=espeak_version())
        audio_record = {"source": "espeak", "voice": timing["voice"]}
    elif args.audio is not None:
        audio = read_wav(args.audio)
        audio_record = {"source": str(args.audio), "wav_sha256": sha256(args.audio)}
    for key, path in (("textgrid", args.textgrid), ("segments", args.segments)):
        if path is not None:
            timing.update({key: str(path), f"{key}_sha256": sha256(path)})
    segments = timed.segments
    if audio is not None:
        segments, found = retime_stops(segments, audio)
        timing["retimed_stops"] = retimed_record(timed.segments, found)
    label = args.input if args.input is not None else str(args.textgrid or args.segments)

    return Timed(label, tuple(segments), timing, audio, audio_record)


def _demo(args) -> int:
    from stimuli.batch.sets import utterance_spec
    from stimuli.designs.sets.vcv import vcv_jobs

    jobs = vcv_jobs(args.consonants.split(","), args.vowels.split(","), args.output)
    s = settings(args)
    run_set([utterance_spec(job.text, job.out, s) for job in jobs], args.output, args)
    sidecars = [json.loads(j.out.with_suffix(".json").read_text("utf-8")) for j in jobs]
    if not args.quiet:
        print(f"demo set written to {args.output.resolve()}/")
        for job, sc in zip(jobs, sidecars, strict=True):
            print(
                f"  {job.out.name}  {sc['frame_count']} frames, {sc['fps']} fps, "
                f"{sc['render']['backend']} ({sc['render']['gl_renderer']})"
            )
    return 0


PHONEMES_EPILOG = """\
examples:
  lipstim phonemes a/b/a --json                 VCV shorthand (also: aba)
  lipstim phonemes "S P IY1 CH" --ipa           ARPAbet in, IPA out
  lipstim phonemes "ˈspiːtʃ"                     IPA
  lipstim phonemes "Don't read(2) 42 words."    text through CMUdict (alternative 2 of read)
  lipstim phonemes "lipreading{L IH1 P R IY2 D IH0 NG} works"
  lipstim phonemes "hello world" --g2p espeak --timing espeak --audio hello.wav
  lipstim phonemes --textgrid aligned.TextGrid --tier phones --json
  lipstim phonemes --segments timing.csv        rows: symbol,start,end[,word]
  lipstim phonemes a/b/a --visemes rhubarb
"""


def _phonemes(args) -> int:
    _check_tier_flags(args)
    if args.audio is not None and args.timing != "espeak":
        raise LipstimError("--audio needs --timing espeak (the other timings make no audio)")
    timed = _timed_segments(args)
    if args.audio is not None:
        from visemes.espeak import write_wav

        write_wav(args.audio, timed.audio, timed.sample_rate)
    if args.visemes:
        from visemes.viseme_sets import to_visemes

        visemes = to_visemes(timed.segments, args.visemes)
        if args.json:
            print(json.dumps([v.as_dict() for v in visemes], indent=1, ensure_ascii=False))
        else:
            for v in visemes:
                print(f"{v.viseme:<5} {v.start:9.6f} {v.end:9.6f}  {' '.join(v.symbols)}")
        return 0
    rows = []
    for s in timed.segments:
        row = s.as_dict()
        if args.ipa:
            from visemes.notation import ipa_symbol

            row["symbol"] = ipa_symbol(s.symbol, s.stress)
        rows.append(row)
    if args.json:
        print(json.dumps(rows, indent=1, ensure_ascii=False))
    else:
        for r in rows:
            print(
                f"{r['symbol']:<5} {r['start']:9.6f} {r['end']:9.6f}  {r.get('word', '')}".rstrip()
            )
    if args.audio is not None and not args.quiet:
        print(
            f"wrote {args.audio} ({len(timed.audio) / timed.sample_rate:.3f} s at "
            f"{timed.sample_rate} Hz)",
            file=sys.stderr,
        )
    return 0


def _tracks(args) -> int:
    from coarticulation.blending import make_tracks
    from stimuli.encode.files import write_atomic
    from visemes.parse import segments_from_input

    suffix = args.output.suffix.lower()
    if suffix not in (".csv", ".json"):
        raise LipstimError(f"output '{args.output}' must end in .csv or .json")
    for extra, ends in ((args.measures, ".csv"), (args.plot, ".png"), (args.textgrid, ".TextGrid")):
        if extra is not None and extra.suffix.lower() != ends.lower():
            raise LipstimError(f"'{extra}' must end in {ends} (e.g. out/aba{ends})")
    tracks = make_tracks(
        segments_from_input(args.input, rate=args.rate),
        fps=args.fps,
        method=args.method,
        rules=args.rules,
    )
    for path in (args.output, args.measures, args.plot, args.textgrid):
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
    written: list = []
    try:  # all of them or none: a failed plot or TextGrid takes the tracks file away too
        write_atomic(args.output, tracks.to_csv() if suffix == ".csv" else tracks.to_json() + "\n")
        written.append(args.output)
        if args.measures is not None:
            from stimuli.face.loader import load_face
            from stimuli.face.measures import measure_tracks, measures_csv

            write_atomic(args.measures, measures_csv(measure_tracks(tracks, load_face(args.face))))
            written.append(args.measures)
        if args.plot is not None:
            from coarticulation.plot import plot_tracks

            plot_tracks(tracks, args.plot)
            written.append(args.plot)
        if args.textgrid is not None:
            from coarticulation.events import write_textgrid

            write_textgrid(args.textgrid, tracks)
            written.append(args.textgrid)
    except BaseException:
        for path in written:
            path.unlink(missing_ok=True)
        raise
    if not args.quiet:
        print(
            f"wrote {', '.join(map(str, written))} ({tracks.n_frames} frames, "
            f"{len(tracks.channels)} channels, {tracks.method})"
        )
    return 0
