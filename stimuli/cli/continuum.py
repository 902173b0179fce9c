"""The track-space commands: ``continuum`` (a graded articulatory continuum set) and ``render``
(render a tracks file, e.g. an edited one)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from stimuli.cli.options import (
    audio_options,
    check_lists,
    list_options,
    render_options,
    run_set,
    runner_options,
    settings,
)

CONTINUUM_EPILOG = """\
examples:
  lipstim continuum b d --context a_a --steps 7 -o aba-ada
  lipstim continuum b d --steps 9 --spacing aperture -o equal-aperture
  lipstim continuum B TH --context i_u --steps 5 -o ibu-ithu
  lipstim continuum b --sweep lip_rounding=0:1 --steps 5 -o rounding
  lipstim continuum b d --sweep lip_rounding=0:1 --steps 5x3 -o grid
  lipstim continuum b d --steps 3 --size 160x120 --view mouth --lists 3 -o small

endpoints: shorthand letters (b, d, th, sh) or ARPAbet (B, D, TH, SH); step 1 is exactly
  the first token (lipstim tracks a/b/a) and the last step the second.
spacing: linear (alpha = k / (n - 1)), or equal steps of what the face shows at the
  consonant release: aperture, width, protrusion (mm), jaw (degrees).
sweeps: any track channel (jaw_deg, orbicularis_oris, lip_closure), a bilateral muscle
  (risorius, zygomatic_major) or lip_rounding, lip_spreading, smile, jaw_opening; set to the
  value over the consonant, eased in and out from the vowels' midpoints.
names: aba-ada_s1 .. aba-ada_s7; aba-ada_s2_w1 (consonant step 2, sweep step 1); aba_w1 ...
rerunning the same command renders only the steps not finished yet (an interrupted run
  resumes); --force renders them all again.
"""

RENDER_EPILOG = """\
examples:
  lipstim tracks a/b/a -o aba.csv && lipstim render aba.csv -o aba.mp4
  lipstim render edited.tracks.csv --phonemes a/b/a -o edited.mp4 --size 320x240
  lipstim render set/aba-ada_s3.tracks.csv --phonemes set/aba-ada_s3.json -o s3-again.mp4
  lipstim render aba.json -o aba.mp4 --view mouth --audio aba.wav

The frame rate is the file's (a CSV's is read from its time column) unless --fps is given.
Without --phonemes a CSV renders the same frames, with an unlabelled phones tier.
"""


def add_parsers(sub, common) -> dict:
    """Add ``continuum`` and ``render`` to ``sub``; return name -> handler."""
    p = sub.add_parser(
        "continuum",
        parents=[common],
        help="render a graded articulatory continuum (b..d, sweeps, 2-D grids)",
        description="Render a continuum between two consonants in one vowel context, made in "
        "track space\n(time-aligned blending of the two pure tokens' tracks), and/or sweeps "
        "of an articulatory\ndimension over the consonant; then trial lists (with step and "
        "alpha columns), review\npages, validation and continuum.json.  Exit status 1 if a "
        "pure endpoint fails validation.",
        epilog=CONTINUUM_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("first", help="first endpoint consonant: b, th, ... or ARPAbet B, TH")
    p.add_argument("second", nargs="?", help="second endpoint consonant (omit for a sweep only)")
    p.add_argument("-o", "--output", required=True, type=Path, help="folder for the set")
    p.add_argument(
        "--context", default="a_a", help="vowels before_after, e.g. a_a, i_u, AE_IY (default a_a)"
    )
    p.add_argument(
        "--steps", default="7", help="steps per axis: N, or NxM for two axes (default 7)"
    )
    p.add_argument(
        "--spacing",
        default="linear",
        help="linear (default), or equal steps of aperture, width, protrusion or jaw at the "
        "consonant release (the first axis)",
    )
    p.add_argument(
        "--sweep",
        action="append",
        default=[],
        metavar="NAME=LO:HI",
        help="also sweep a channel or dimension over the consonant (repeatable, 2 axes at most)",
    )
    list_options(p)
    runner_options(p, "step")
    render_options(p)

    p = sub.add_parser(
        "render",
        parents=[common],
        help="render a tracks file (.csv or .json) to video",
        description="Render a tracks file (what lipstim tracks writes, or a stimulus's "
        ".tracks.csv, edited or not)\nwith the usual render options: video plus sidecar JSON, "
        "tracks CSV and TextGrid.",
        epilog=RENDER_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("tracks", type=Path, help="tracks file, .csv or .json")
    p.add_argument("-o", "--output", required=True, type=Path, help="output video, .mp4")
    p.add_argument(
        "--phonemes",
        metavar="SOURCE",
        help="the phonemes for the sidecar and TextGrid: an input (a/b/a), a TextGrid, a "
        "segment list or a stimulus sidecar (.json); default: the JSON's own, none for a CSV",
    )
    render_options(p, method=False)  # the tracks are given
    audio_options(p)
    runner_options(p, "video", workers=False)
    p.set_defaults(fps=None)
    for action in p._actions:
        if action.dest == "fps":
            action.help = "frame rate; default: the tracks file's (checked against its times)"
    return {"continuum": _continuum, "render": _render}


def _continuum(args) -> int:
    from stimuli.batch.sets import continuum_specs
    from stimuli.cli.sets import finish_folder
    from stimuli.designs.sets.continuum import plan_continuum, write_plan

    check_lists(args)
    s = settings(args)
    plan = plan_continuum(
        args.first,
        args.second,
        args.output,
        s,
        context=args.context,
        steps=args.steps,
        spacing=args.spacing,
        sweeps=args.sweep,
    )
    run = run_set(continuum_specs(plan), args.output, args)
    axes = " x ".join(f"{ax.steps} {ax.kind} steps ({ax.spacing.name})" for ax in plan.axes)
    line = f"continuum {plan.stem}: {axes}; continuum.json"
    return finish_folder(args, write_plan(plan), run, before=[line])


def _render(args) -> int:
    import json

    from coarticulation.timebase import fps_string
    from stimuli.batch.recipes import TracksFile
    from stimuli.batch.sets import check_mp4, utterance_spec
    from stimuli.designs.pipeline.tracks_file import phonemes_from, read_tracks_file, with_phonemes
    from stimuli.encode.files import sha256
    from stimuli.face.loader import load_face

    check_mp4(args.output)
    tracks = read_tracks_file(args.tracks, fps=args.fps, face=load_face(args.face))
    origin = "the tracks file" if tracks.segments else None
    if args.phonemes is not None:
        segments, origin = phonemes_from(args.phonemes, rate=args.rate)
        tracks = with_phonemes(tracks, segments, f"--phonemes {args.phonemes}")
    if args.fps is None:
        args.fps = fps_string(tracks.fps)
    from coarticulation.rules import track_channels

    speech = [c.name for c in track_channels()]
    at_rest = [c for c in speech if c not in tracks.channels]
    if at_rest and not args.quiet:  # documented: a channel not in the file is at rest (0)
        print(f"note: {len(at_rest)} of the {len(speech)} speech channels are not in "
              f"{args.tracks} and stay at rest: {', '.join(at_rest)}", file=sys.stderr)  # fmt: skip
    source = {
        "file": str(args.tracks),
        "sha256": sha256(args.tracks),
        "fps": fps_string(tracks.fps),
        "frames": tracks.n_frames,
        "channels": list(tracks.channels),
        **({"channels_at_rest": at_rest} if at_rest else {}),
        "phonemes": origin,
    }
    recipe = TracksFile(tracks, f"tracks {args.tracks.name}")
    spec = utterance_spec(recipe.label, args.output, settings(args), recipe=recipe,
                          annotation={"tracks_source": source})  # fmt: skip
    run = run_set([spec], args.output.parent, args)
    sidecar = json.loads(args.output.with_suffix(".json").read_text(encoding="utf-8"))
    if not args.quiet:
        stem = args.output.with_suffix("")
        kept = " (kept: already rendered; --force renders it again)" if run.count("skipped") else ""
        print(f"wrote {args.output} ({sidecar['frame_count']} frames at {sidecar['fps']} fps)"
              + kept)  # fmt: skip
        print(f"      {stem}.json, {stem}.tracks.csv, {stem}.TextGrid")
    return 0
