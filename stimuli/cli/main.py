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
    g.add_argument(
        "--antialias",
        choices=("ssaa2", "msaa4", "none"),
        default="ssaa2",
        help="ssaa2: 2x2 supersampling, byte-reproducible (default); msaa4: 4x multisampling",
    )
    g.add_argument(
        "--lighting", default="studio", help="lighting preset: studio or flat (default studio)"
    )
    g.add_argument(
        "--background",
        default="grey18",
        help="background preset: grey18, black, white, green (default grey18)",
    )
    g.add_argument(
        "--exposure", type=float, default=1.0, help="linear gain on the whole image (default 1)"
    )
    g.add_argument(
        "--luminance",
        type=float,
        default=None,
        metavar="Y",
        help="equalise: set the exposure so the mean relative luminance is Y (0..1, e.g. 0.15)",
    )
    g.add_argument("--webm", action="store_true", help="also write NAME.webm (VP9, Opus audio)")
    g.add_argument(
        "--frames",
        nargs="?",
        const="png8",
        default=None,
        choices=("png8", "png16", "tiff16", "exr-half", "exr-float"),
        help="also write every frame: png8 (the default when given alone), png16, tiff16 "
        "(sRGB), exr-half, exr-float (linear light)",
    )
    g.add_argument(
        "--lead-in-ms",
        type=float,
        default=0.0,
        metavar="MS",
        help="neutral frames before the utterance (ms)",
    )
    g.add_argument(
        "--lead-out-ms",
        type=float,
        default=0.0,
        metavar="MS",
        help="neutral frames after the utterance (ms)",
    )


def _audio_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("audio")
    g.add_argument(
        "--audio",
        type=Path,
        default=None,
        metavar="FILE.wav",
        help="mono 16-bit WAV to mux; its t = 0 is the utterance's (after any lead-in)",
    )
    g.add_argument(
        "--audio-offset-ms",
        type=float,
        default=0.0,
        metavar="MS",
        help="audio-video offset in ms: positive delays the audio, negative = audio first",
    )
    g.add_argument(
        "--audio-codec", choices=("aac", "flac"), default="aac", help="MP4 audio (default aac)"
    )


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
        epilog="examples:\n  lipstim say a/b/a -o out/aba.mp4\n"
        "  lipstim say 'AA1 M AA1' --fps 30000/1001 -o out/ama.mp4\n"
        "  lipstim say a/b/a -o out/aba.mp4 --audio aba.wav --audio-offset-ms -40 --webm\n"
        "  lipstim say a/b/a -o out/aba.mp4 --frames exr-half --antialias msaa4",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("input", help="VCV shorthand (a/b/a) or ARPAbet ('AA1 B AA1')")
    p.add_argument("-o", "--output", required=True, type=Path, help="output video, .mp4")
    _render_options(p)
    _audio_options(p)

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

    audio = {}
    if getattr(args, "audio", None) is not None:
        audio = {
            "audio": args.audio,
            "audio_offset_ms": args.audio_offset_ms,
            "audio_codec": args.audio_codec,
        }

    return Settings(
        fps=args.fps,
        size=args.size,
        view=args.view,
        rate=args.rate,
        crf=args.crf,
        gl=args.gl,
        antialias=args.antialias,
        lighting=args.lighting,
        background=args.background,
        exposure=args.exposure,
        luminance_target=args.luminance,
        frames=args.frames,
        webm=args.webm,
        lead_in_ms=args.lead_in_ms,
        lead_out_ms=args.lead_out_ms,
        **audio,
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
        files = sidecar["files"]
        if "webm" in files:
            print(f"      {stem}.webm")
        if "frames" in sidecar:
            frames = sidecar["frames"]
            print(f"      {frames['count']} frames in {stem.parent / frames['folder']}/")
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


def _doctor(args) -> int:
    from stimuli.cli.doctor import run_doctor

    return run_doctor(print)


COMMANDS = {"say": _say, "demo": _demo, "phonemes": _phonemes, "tracks": _tracks, "doctor": _doctor}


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
