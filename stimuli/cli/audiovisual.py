"""The audiovisual commands: ``mcgurk`` (visual token x audio token x audio-video offset,
with trial lists, review pages and validation)."""

from __future__ import annotations

import argparse
from pathlib import Path

from stimuli.cli.options import (
    check_lists,
    list_options,
    render_options,
    run_set,
    runner_options,
    settings,
    speech_source_options,
)

EPILOG = """\
examples:
  lipstim mcgurk --visual g --audio b --context a_a --offsets-ms -100,0,100 -o mcgurk
  lipstim mcgurk --visual b,d,g --audio b,d,g --matrix -o matrix
  lipstim mcgurk --visual g --audio b --align onset --offsets-ms -200,-100,0,100,200 \\
      --lead-in-ms 200 --lead-out-ms 200 -o onset
  lipstim mcgurk --visual g --audio b --source recording --recordings rec/ -o rec
  lipstim mcgurk --visual g --audio b --source mbrola --voice mb-us1 -o mbrola

names: V-aga_A-aba_+100ms.mp4 (visual token, audio token, offset with its sign; _onset is
added with --align onset).  Positive offsets: the audio comes later than the video.
The audio is aligned at the consonant release: the video's is the end of the visual
consonant in its tracks, the audio's the stop burst found in the audio (docs/designs.md).
--source recording reads TOKEN.wav + TOKEN.TextGrid (aba.wav, aba.TextGrid) from --recordings.
Rerunning the same command renders only the pairs not finished yet (an interrupted run
resumes); --force renders them all again.
"""


def add_parsers(sub, common) -> dict:
    """Add ``mcgurk`` to ``sub``; return name -> handler."""
    p = sub.add_parser(
        "mcgurk",
        parents=[common],
        help="render an audiovisual (McGurk) set: visual token x audio token x offsets",
        description="Render each visual token's video with each audio token's speech, the "
        "audio shifted so\nits consonant release (or onset) falls at the video's plus the "
        "offset; then trial lists\n(conditions.csv with visual, audio, offset_ms, congruent), "
        "review pages and the validation report.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("-o", "--output", required=True, type=Path, help="folder for the set")
    p.add_argument("--visual", required=True, help="visual consonant(s), shorthand: g or b,d,g")
    p.add_argument(
        "--audio", dest="audio_tokens", required=True, help="audio consonant(s): b or b,d,g"
    )
    p.add_argument(
        "--context", default="a_a", help="vowels before_after the consonant (default a_a)"
    )
    p.add_argument(
        "--offsets-ms",
        default="0",
        metavar="MS,...",
        help="audio-video offsets, ms; positive = audio later (default 0)",
    )
    p.add_argument(
        "--matrix",
        action="store_true",
        help="every visual with every audio consonant (congruent and incongruent); "
        "otherwise they are paired in order",
    )
    p.add_argument(
        "--align",
        choices=("release", "onset"),
        default="release",
        help="anchor: consonant release (default; the burst of a stop) or closure onset",
    )
    p.add_argument(
        "--visual-timing",
        choices=("source", "default"),
        default="source",
        help="the video's timing: the visual token's own speech from --source (default) or "
        "lipstim's default duration model",
    )
    list_options(p)
    runner_options(p, "pair")
    render_options(p)
    speech_source_options(p, "--source", "source", ("espeak", "mbrola", "recording"), "espeak")
    return {"mcgurk": _mcgurk}


def _mcgurk(args) -> int:
    from stimuli.batch.sets import mcgurk_specs
    from stimuli.cli.sets import finish_folder, speech_source
    from stimuli.designs.sets.mcgurk import plan_mcgurk

    check_lists(args)
    source = speech_source(args.source, args.voice, args.recordings)
    pairs = plan_mcgurk(
        args.visual,
        args.audio_tokens,
        args.output,
        context=args.context,
        offsets_ms=args.offsets_ms,
        matrix=args.matrix,
        align=args.align,
    )
    specs = mcgurk_specs(pairs, settings(args), source, args.visual_timing)
    run = run_set(specs, args.output, args)
    congruent = sum(p.congruent for p in pairs)
    line = f"  {congruent} congruent, {len(pairs) - congruent} incongruent"
    return finish_folder(args, [p.out.with_suffix(".json") for p in pairs], run, after=[line])
