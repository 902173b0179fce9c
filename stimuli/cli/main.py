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
  lipstim vcv --consonants b,d,g --vowels a,i,u -o set
                                            a VCV set with trial lists, review pages, validation
  lipstim degrade set/*.mp4 --apply blur:sigma=3 -o blurred
                                            degrade videos (blur, bandpass, mosaic, noise, ...)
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
    p.add_argument(
        "--notation",
        choices=("auto", "shorthand", "arpabet", "ipa", "text"),
        default="auto",
        help="how to read INPUT (default: auto, see docs/inputs.md)",
    )
    p.add_argument(
        "--g2p",
        choices=("cmudict", "espeak"),
        default="cmudict",
        help="words to phonemes: CMUdict (default) or espeak-ng's letter-to-sound rules",
    )
    p.add_argument(
        "--timing",
        choices=("default", "espeak"),
        default="default",
        help="default duration model, or espeak-ng's own timing (with audio)",
    )
    p.add_argument("--voice", default="en-us", help="espeak-ng voice (en-us; MBROLA: mb-us1)")
    p.add_argument("--audio", type=Path, help="with --timing espeak: write the speech as WAV")
    p.add_argument("--textgrid", type=Path, help="read the timing from a Praat TextGrid")
    p.add_argument("--tier", help="the TextGrid's phone tier (default: phones)")
    p.add_argument("--word-tier", help="the TextGrid's word tier (default: words)")
    p.add_argument(
        "--spn",
        choices=("error", "silence"),
        default=None,
        help="TextGrid 'spn' (spoken noise) intervals: error (default) or silence",
    )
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
        help="also pose the default face per frame and write its measures (CSV): time, "
        "phoneme, lip_aperture_mm, lip_width_mm, lip_protrusion_mm, jaw_deg, incisor_gap_mm",
    )
    p.add_argument("--plot", type=Path, help="also write a PNG of the tracks over the phonemes")
    p.add_argument("--textgrid", type=Path, help="also write a Praat TextGrid (phones, events)")
    p.add_argument(
        "--method",
        default="waters-parke",
        help="blending method: waters-parke (default) or cohen-massaro-1993",
    )
    p.add_argument("--rules", default="rules", help="context rule table, by name or path (.toml)")
    p.add_argument("--fps", default="30", help="frame rate, exact: 25, 30, 30000/1001 (default 30)")
    p.add_argument(
        "--rate", type=float, default=1.0, help="speaking rate factor, 0.25..4 (default 1.0)"
    )

    _design_commands(sub, common)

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

    _face_parsers(sub, common)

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


def _design_commands(sub, common) -> None:
    """The ``vcv``, ``degrade`` and ``review`` subcommands (stimulus sets)."""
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
        "\nnames: aba.mp4, or a-b-a_r1.mp4 ... with --repetitions > 1 (identical copies unless "
        "--jitter).",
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
    p.add_argument(
        "--lists", type=int, default=0, help="also write N counterbalanced orders in lists/"
    )
    p.add_argument("--list-seed", type=int, default=0, help="seed of the list orders (default 0)")
    _render_options(p)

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
    p.add_argument(
        "--lists", type=int, default=0, help="also write N counterbalanced orders in lists/"
    )
    p.add_argument("--list-seed", type=int, default=0, help="seed of the list orders (default 0)")


def _degradations_help() -> str:
    try:
        from stimuli.designs.degrade_specs import describe

        return describe()
    except LipstimError as exc:
        return f"  (the degradations table cannot be read: {exc})"


def _face_parsers(sub, common) -> None:
    """The face commands: face, rig, check-rig, still (issue 4)."""
    raw = argparse.RawDescriptionHelpFormatter
    p = sub.add_parser(
        "face",
        parents=[common],
        help="list the built-in faces, describe or export one",
        description="List the built-in faces (one per line, name first), describe one, or "
        "export its skin as a mesh (PLY, OBJ, GLB) with its landmarks for lipstim rig.",
        epilog="example:\n  lipstim face --list\n  lipstim face adult_male\n"
        "  lipstim face child --export child.ply --landmarks child.landmarks.toml",
        formatter_class=raw,
    )
    p.add_argument("name", nargs="?", default="default", help="a built-in face, or a face/rig TOML")
    p.add_argument("--list", action="store_true", help="list the built-in faces")
    p.add_argument("--export", type=Path, help="write the skin mesh (.ply, .obj, .glb, .stl)")
    p.add_argument("--landmarks", type=Path, help="with --export: also write its landmarks file")

    p = sub.add_parser(
        "rig",
        parents=[common],
        help="rig a mesh from a landmarks file",
        description="Make a rig (TOML) for your own mesh from a landmarks file: units and "
        "orientation are normalised, the muscles placed from the landmarks by the recipe "
        "face's rules.  Check it with lipstim check-rig.",
        epilog="example:\n  lipstim rig head.ply --landmarks head.landmarks.toml -o head.rig.toml\n"
        "  lipstim rig head.obj --landmarks lm.toml --recipe adult_female -o head.rig.toml",
        formatter_class=raw,
    )
    p.add_argument("mesh", type=Path, help="the mesh (OBJ, PLY, GLB/glTF), mouth cut open")
    p.add_argument(
        "--landmarks", required=True, type=Path, help="landmarks TOML (see docs/faces.md)"
    )
    p.add_argument("-o", "--output", required=True, type=Path, help="the rig to write (.toml)")
    p.add_argument(
        "--recipe", default="default", help="built-in face whose muscles, teeth ... to use"
    )

    p = sub.add_parser(
        "check-rig",
        parents=[common],
        help="check that a rig is complete and plausible",
        description="Validate a rig against its mesh and say precisely what is missing or "
        "implausible (exit status 1 if anything is wrong).",
        epilog="example:\n  lipstim check-rig head.ply head.rig.toml\n  lipstim check-rig head.rig.toml",
        formatter_class=raw,
    )
    p.add_argument("paths", nargs="+", type=Path, help="[MESH] RIG")

    p = sub.add_parser(
        "still",
        parents=[common],
        help="render one still of a face (PNG)",
        description="Render one still: a face (built-in, face TOML or rig) in a view, holding a "
        "phoneme's target and/or an expression.",
        epilog="example:\n  lipstim still --face child --view three-quarter --phoneme AA -o aa.png\n"
        "  lipstim still --rig head.rig.toml --expression happiness -o happy.png",
        formatter_class=raw,
    )
    p.add_argument(
        "--face", default=None, help="built-in face name or a face/rig TOML (default: default)"
    )
    p.add_argument("--rig", type=Path, default=None, help="a rig TOML (instead of --face)")
    p.add_argument("--view", default="front", help="front, three-quarter, profile or mouth")
    p.add_argument("--phoneme", default=None, help="hold this phoneme's target (ARPAbet, e.g. AA)")
    p.add_argument(
        "--expression", default=None, help="add an expression (happiness ... or an action unit)"
    )
    p.add_argument(
        "--size", type=_size, default=(640, 480), help="WIDTHxHEIGHT, even (default 640x480)"
    )
    p.add_argument("--gl", choices=("auto", "egl", "osmesa"), default=None, help="OpenGL platform")
    p.add_argument("-o", "--output", required=True, type=Path, help="the PNG to write")


def _face(args) -> int:
    from stimuli.face.params import list_presets

    if args.list:
        for name, description in list_presets():
            print(f"{name:<14} {description}")
        return 0
    import numpy as np

    from stimuli.face.face import load_face

    face = load_face(args.name)
    if args.export:
        from stimuli.face.export import export_landmarks, export_mesh

        export_mesh(face, args.export)
        if args.landmarks:
            export_landmarks(face, args.landmarks)
        if not args.quiet:
            print(f"wrote {args.export}" + (f" and {args.landmarks}" if args.landmarks else ""))
        return 0
    if args.landmarks:
        raise LipstimError(
            "--landmarks goes with --export (lipstim face NAME --export M.ply --landmarks L.toml)"
        )
    print(f"{face.name}: {face.origin}")
    for name, part in face.parts.items():
        print(f"  {name:<12} {len(part.vertices):6d} vertices {len(part.faces):6d} triangles")
    lm = face.landmarks
    ipd = float(np.linalg.norm(lm["eye_centre_l"] - lm["eye_centre_r"]))
    print(
        f"  mouth width {face.lip_width(face.parts['skin'].vertices):.1f} mm, interpupillary {ipd:.1f} mm"
    )
    print(f"  muscles: {', '.join(face.muscle_names)}")
    return 0


def _rig(args) -> int:
    from stimuli.face.usermesh import make_rig

    doc = make_rig(args.mesh, args.landmarks, args.output, recipe=args.recipe)
    if not args.quiet:
        print(
            f"wrote {args.output}: {len(doc['landmarks'])} landmarks, {len(doc['muscles'])} muscles ({args.recipe} recipe)"
        )
        print(f"check it with: lipstim check-rig {args.mesh} {args.output}")
    return 0


def _check_rig(args) -> int:
    from stimuli.face.checkrig import check_rig

    if len(args.paths) > 2:
        raise LipstimError("check-rig takes [MESH] RIG (one or two paths)")
    mesh, rig = (args.paths[0], args.paths[1]) if len(args.paths) == 2 else (None, args.paths[0])
    findings = check_rig(rig, mesh)
    for line in findings:
        print(line)
    errors = sum(line.startswith("error") for line in findings)
    if not errors and not args.quiet:
        print(f"{rig}: rig OK ({len(findings)} warnings)")
    return 1 if errors else 0


def _still(args) -> int:
    from stimuli.encode.colour import transfer_lut
    from stimuli.encode.frames import write_png
    from stimuli.face.expressions import combine, expression_values
    from stimuli.face.face import load_face
    from stimuli.render.pyrender_adapter import FaceRenderer

    if args.rig is not None and args.face is not None:
        raise LipstimError("give --face or --rig, not both")
    face = load_face(str(args.rig) if args.rig is not None else (args.face or "default"))
    values: dict = {}
    if args.phoneme:
        from visemes.targets import load_targets

        targets = load_targets()
        symbol = args.phoneme.upper().rstrip("012")
        if symbol not in targets.targets:
            raise LipstimError(
                f"unknown phoneme '{args.phoneme}'; valid: {', '.join(targets.targets)}"
            )
        values = dict(targets[symbol].values)
    if args.expression:
        values = combine(values, expression_values(args.expression, face.channels))
    if args.output.suffix.lower() != ".png":
        raise LipstimError(f"output '{args.output}' must end in .png")
    with FaceRenderer(face.parts, view=args.view, size=args.size, backend=args.gl) as r:
        image = r.render(face.pose(values))
        meta = {
            "lipstim:face": face.name,
            "lipstim:view": args.view,
            "lipstim:renderer": r.gl_renderer,
        }
    meta["lipstim:pose"] = json.dumps(
        {k: round(v, 4) for k, v in values.items() if v}, sort_keys=True
    )
    args.output.parent.mkdir(parents=True, exist_ok=True)
    write_png(args.output, transfer_lut("gamma-2.2", "srgb")[image], meta)
    if not args.quiet:
        print(f"wrote {args.output} ({args.size[0]}x{args.size[1]}, {face.name}, {args.view})")
    return 0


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


def _vcv(args) -> int:
    from stimuli.designs.vcv_set import finish_set, plan_vcv_set, render_vcv_set

    if args.lists < 0:
        raise LipstimError(f"--lists {args.lists}: give 0 (none) or more")
    tokens = plan_vcv_set(args.consonants, args.vowels, args.output, args.repetitions, args.jitter)
    update, close = _progress(args.quiet)
    try:
        paths = render_vcv_set(tokens, _settings(args), on_frame=update)
    finally:
        close()
    report = finish_set(args.output, paths, lists=args.lists, seed=args.list_seed)
    if not args.quiet:
        _set_summary(args.output, len(paths), report)
    return _validation_status(args.output, report)


def _validation_status(folder: Path, report: dict) -> int:
    """Exit status 1, with one line on stderr, if a stimulus fails validation."""
    failed = report["summary"]["fail"]
    if failed:
        print(
            f"lipstim: error: {failed} stimuli fail validation; see {folder / 'validation.txt'}",
            file=sys.stderr,
        )
        return 1
    return 0


def _set_summary(folder: Path, n: int, report: dict) -> None:
    v = report["summary"]
    print(f"{n} stimuli in {folder.resolve()}/")
    print("  trial lists: conditions.csv, timeline.json, stimuli.csv")
    print("  review: index.html, review/*.contact.png, review/*.tracks.png")
    print(
        f"  validation: {v['pass']} pass, {v['warning']} with warnings, {v['fail']} fail "
        "(validation.txt)"
    )


def _degrade(args) -> int:
    from stimuli.designs.degrade_specs import load_specs, parse_spec
    from stimuli.designs.degrade_video import degrade_video, equalise_set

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
        )
    else:
        for v, out in zip(args.videos, outs, strict=True):
            degrade_video(v, out, specs, condition=args.condition)
    if not args.no_review:
        return _review_folder(args.output, outs, 0, 0, args.quiet)
    if not args.quiet:
        print(f"{len(outs)} videos written to {args.output.resolve()}/")
    return 0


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
    from stimuli.designs.trials import find_sidecars
    from stimuli.designs.vcv_set import finish_set

    paths = find_sidecars(folder)
    if videos is not None:
        wanted = {v.with_suffix(".json").name for v in videos}
        paths = [p for p in paths if p.name in wanted]
    if not paths:
        raise LipstimError(f"no stimulus sidecars (*.json) in {folder}; render a set first")
    report = finish_set(folder, paths, lists=lists, seed=seed)
    if not quiet:
        _set_summary(folder, len(paths), report)
    return _validation_status(folder, report)


def _review(args) -> int:
    if args.lists < 0:
        raise LipstimError(f"--lists {args.lists}: give 0 (none) or more")
    return _review_folder(args.folder, None, args.lists, args.list_seed, args.quiet)


def _phonemes(args) -> int:
    pass


def _phonemes(args) -> int:
    from visemes.parse import timed_segments

    for flag, value in (
        ("--tier", args.tier),
        ("--word-tier", args.word_tier),
        ("--spn", args.spn),
    ):
        if value is not None and args.textgrid is None:
            raise LipstimError(f"{flag} applies to --textgrid FILE only")
    if args.audio is not None and args.timing != "espeak":
        raise LipstimError("--audio needs --timing espeak (the other timings make no audio)")
    timed = timed_segments(
        args.input,
        rate=args.rate,
        g2p=args.g2p,
        notation=args.notation,
        timing=args.timing,
        voice=args.voice,
        textgrid=args.textgrid,
        tier=args.tier,
        word_tier=args.word_tier,
        spn=args.spn or "error",
        segments_file=args.segments,
    )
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
    written = [args.output]
    write_atomic(args.output, tracks.to_csv() if suffix == ".csv" else tracks.to_json() + "\n")
    if args.measures is not None:
        from stimuli.face.face import load_face
        from stimuli.face.measures import measure_tracks, measures_csv

        write_atomic(args.measures, measures_csv(measure_tracks(tracks, load_face())))
        written.append(args.measures)
    if args.plot is not None:
        from coarticulation.plot import plot_tracks

        plot_tracks(tracks, args.plot)
        written.append(args.plot)
    if args.textgrid is not None:
        from coarticulation.events import write_textgrid

        write_textgrid(args.textgrid, tracks)
        written.append(args.textgrid)
    if not args.quiet:
        print(
            f"wrote {', '.join(map(str, written))} ({tracks.n_frames} frames, "
            f"{len(tracks.channels)} channels, {tracks.method})"
        )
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
    "vcv": _vcv,
    "degrade": _degrade,
    "review": _review,
    "face": _face,
    "rig": _rig,
    "check-rig": _check_rig,
    "still": _still,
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
