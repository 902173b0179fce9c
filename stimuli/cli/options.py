"""Options and helpers shared by the ``lipstim`` commands: rendering and audio option groups,
the :class:`~stimuli.designs.pipeline.stimulus.Settings` they build, progress bars, the version."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from coarticulation.blending import DEFAULT_METHOD
from coarticulation.timebase import DEFAULT_FPS
from stimuli.face.face import DEFAULT_FACE
from visemes.errors import LipstimError


def size_arg(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not WIDTHxHEIGHT, e.g. 640x480") from None
    return w, h


def face_option(p) -> None:
    """``--face``: the talker, for every command that renders or measures a face."""
    p.add_argument(
        "--face",
        default=DEFAULT_FACE,
        help="the talker: a built-in face or talker (lipstim face --list), a talker spec "
        "(talker:sex=0.2,age=34,ancestry=african:0.7+caucasian:0.3,seed=4), or a face, "
        f"talker or rig TOML (default {DEFAULT_FACE})",
    )


def method_option(p) -> None:
    """``--method``: the coarticulation (blending) method that makes the tracks."""
    p.add_argument(
        "--method",
        default=DEFAULT_METHOD,
        help=f"blending method: waters-parke or cohen-massaro-1993 (default {DEFAULT_METHOD})",
    )


def render_options(p: argparse.ArgumentParser, method: bool = True) -> None:
    """The rendering options every command that renders speech shares (``method``: and
    ``--method``, for the commands that make their own tracks); their defaults are
    :class:`~stimuli.designs.pipeline.stimulus.Settings`' (tested)."""
    g = p.add_argument_group("rendering")
    face_option(g)
    if method:
        method_option(g)
    g.add_argument(
        "--expression",
        metavar="NAME[:WEIGHT][@START-END]",
        default=None,
        help="add an emotion (happiness, sadness, surprise, fear, anger, disgust) or an "
        "action unit (AU12 ...) to the speech, at WEIGHT 0..1 (default 1): held over the "
        "whole stimulus, or from START to END s of the video with ramps (@0.2-1.4, "
        "@0.2-1.4~0.1 for 0.1 s ramps); join layers with + (default: none)",
    )
    g.add_argument(
        "--fps",
        default=DEFAULT_FPS,
        help=f"frame rate, exact: 25, 30, 30000/1001, 50, 60 (default {DEFAULT_FPS})",
    )
    g.add_argument(
        "--size", type=size_arg, default=(640, 480), help="WIDTHxHEIGHT, even (default 640x480)"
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
        "--detail",
        default="reduced",
        help="level of detail drawn (stimuli/render/data/detail.toml): reduced (default; "
        "flat, evenly coloured skin away from the mouth drawn with fewer triangles, within "
        "half a pixel, and no triangle that always faces away from the camera or lies under "
        "the haircut) or full (every triangle)",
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
    blink_options(p)


def blink_options(p: argparse.ArgumentParser) -> None:
    """``--blinks``, ``--blink-guard-ms``, ``--blink-seed``, ``--blink-table``: natural eye
    blinks (coarticulation/blinks.py); the values are checked by the library, so a bad one
    is a one-line error."""
    g = p.add_argument_group("eye blinks")
    g.add_argument(
        "--blinks",
        default="natural",
        metavar="natural|none",
        help="natural: seeded spontaneous blinks (about 15 a minute, 150-250 ms, clear of "
        "every consonant's closure and release; default); none: the eyes stay open",
    )
    g.add_argument(
        "--blink-guard-ms",
        type=float,
        default=None,
        metavar="MS",
        help="no blink within MS of a consonant's start or end (default 150, the table's)",
    )
    g.add_argument(
        "--blink-seed",
        type=int,
        default=0,
        metavar="N",
        help="seed of the blink schedule; each stimulus's comes from it and the stimulus's "
        "timed phonemes (default 0)",
    )
    g.add_argument(
        "--blink-table",
        default="blinks",
        metavar="NAME|FILE.toml",
        help="blink parameters: rate, durations, profile, guard "
        "(default: the shipped coarticulation/data/blinks.toml)",
    )


def audio_options(p: argparse.ArgumentParser) -> None:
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


def speech_source_options(p: argparse.ArgumentParser, flag: str, dest: str, choices, default):
    """The speech-audio source options of the set commands: ``flag`` (``--audio`` for vcv,
    ``--source`` for mcgurk) with ``choices``, ``--voice``, ``--recordings DIR`` and
    ``--audio-codec``."""
    g = p.add_argument_group("speech audio")
    g.add_argument(
        flag,
        dest=dest,
        choices=choices,
        default=default,
        help="where the speech comes from: espeak (espeak-ng), mbrola (an MBROLA voice "
        "through espeak-ng; opt-in install), recording (--recordings DIR)"
        + (", or none (silent video)" if "none" in choices else "")
        + f" (default {default})",
    )
    g.add_argument(
        "--voice", default=None, help="espeak-ng voice (espeak: en-us; mbrola: mb-us1, mb-us2 ...)"
    )
    g.add_argument(
        "--recordings",
        type=Path,
        default=None,
        metavar="DIR",
        help="with recording: a folder of TOKEN.wav (mono 16-bit) + TOKEN.TextGrid, e.g. "
        "aba.wav, aba.TextGrid",
    )
    g.add_argument(
        "--audio-codec",
        choices=("aac", "flac"),
        default="aac",
        help="MP4 audio (default aac; flac is lossless)",
    )


def version() -> str:
    from importlib import metadata

    try:
        return metadata.version("lipstim")
    except metadata.PackageNotFoundError:
        return "unknown"


def settings(args):
    """The :class:`~stimuli.designs.pipeline.stimulus.Settings` of the rendering options; the blink
    options are checked here, so a bad one fails before any work."""
    from stimuli.designs.pipeline.stimulus import Settings, blink_params

    audio = {}
    for key in ("audio_codec", "audio_offset_ms"):
        if getattr(args, key, None) is not None:
            audio[key] = getattr(args, key)
    if getattr(args, "audio", None) is not None:
        audio["audio"] = args.audio

    s = Settings(
        face=args.face,
        method=getattr(args, "method", DEFAULT_METHOD),
        expression=args.expression,
        fps=args.fps,
        size=args.size,
        view=args.view,
        rate=args.rate,
        crf=args.crf,
        gl=args.gl,
        antialias=args.antialias,
        detail=args.detail,
        lighting=args.lighting,
        background=args.background,
        exposure=args.exposure,
        luminance_target=args.luminance,
        frames=args.frames,
        webm=args.webm,
        lead_in_ms=args.lead_in_ms,
        lead_out_ms=args.lead_out_ms,
        blinks=args.blinks,
        blink_guard_ms=args.blink_guard_ms,
        blink_seed=args.blink_seed,
        blink_table=args.blink_table,
        **audio,
    )
    blink_params(s)
    if s.expression is not None:
        from stimuli.face.expressions import parse_expression

        parse_expression(s.expression)  # a bad one fails before any work
    return s


def list_options(p: argparse.ArgumentParser) -> None:
    """``--lists`` and ``--list-seed``: the counterbalanced orders a set's folder gets."""
    p.add_argument(
        "--lists", type=int, default=0, help="also write N counterbalanced orders in lists/"
    )
    p.add_argument("--list-seed", type=int, default=0, help="seed of the list orders (default 0)")


def check_lists(args) -> None:
    from visemes.limits import MAX_LISTS, check_count

    if args.lists < 0:
        raise LipstimError(f"--lists {args.lists}: give 0 (none) or more")
    check_count(args.lists, MAX_LISTS, "--lists")


def runner_options(p: argparse.ArgumentParser, what: str, workers: bool = True) -> None:
    """``--force`` (and ``--workers``): how a command's stimuli go through the one runner."""
    p.add_argument(
        "--force",
        action="store_true",
        help=f"render every {what} again (default: keep each {what} already rendered with the "
        "same render key: input, settings, face, audio and software)",
    )
    if not workers:
        p.set_defaults(workers=1)
        return
    p.add_argument(
        "--workers",
        type=int,
        default=1,
        metavar="N",
        help="render in N worker processes (default 1: in this process, a progress bar per "
        "stimulus)",
    )


def run_set(specs, out_dir, args):
    """Render ``specs`` into ``out_dir`` through the one runner
    (:func:`stimuli.batch.runner.run_specs`) with the command's ``--force``, ``--workers``
    and ``--gl``, frame progress unless ``--quiet``; a failed stimulus is an error after the
    others are written.  Returns the :class:`~stimuli.batch.runner.Run`."""
    from stimuli.batch.runner import run_specs

    update, close = progress(args.quiet)
    try:
        run = run_specs(
            specs, out_dir, workers=args.workers, force=getattr(args, "force", False),
            gl=args.gl, on_frame=update,
        )  # fmt: skip
    finally:
        close()
    run.raise_failed()
    return run


def progress(quiet: bool):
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
