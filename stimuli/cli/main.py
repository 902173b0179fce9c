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


def _doctor(args) -> int:
    from stimuli.cli.doctor import run_doctor

    return run_doctor(print)


COMMANDS = {"say": _say, "demo": _demo, "phonemes": _phonemes, "tracks": _tracks, "doctor": _doctor}
COMMANDS.update({"face": _face, "rig": _rig, "check-rig": _check_rig, "still": _still})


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
