"""The face commands: ``face`` (list, describe, export), ``rig`` (rig your own mesh from a
landmarks file), ``check-rig`` and ``still`` (one rendered PNG of a pose).  See docs/faces.md."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from stimuli.cli.options import size_arg, version
from stimuli.face.face import DEFAULT_FACE
from visemes.errors import LipstimError


def add_parsers(sub, common) -> dict:
    """Add ``face``, ``rig``, ``check-rig`` and ``still`` to ``sub``; return name -> handler."""
    raw = argparse.RawDescriptionHelpFormatter
    p = sub.add_parser(
        "face",
        parents=[common],
        help="list the built-in faces and talkers, describe or export one",
        description="List the built-in faces and talkers (one per line, name first), describe "
        "one (a talker with its parameters), or "
        "export its skin as a mesh (PLY, OBJ, GLB) with its landmarks for lipstim rig.",
        epilog="example:\n  lipstim face --list\n  lipstim face adult_male\n  lipstim face amara\n"
        '  lipstim face "talker:sex=0.2,age=34,ancestry=african:0.7+caucasian:0.3,seed=4"\n'
        "  lipstim face child --export child.ply --landmarks child.landmarks.toml",
        formatter_class=raw,
    )
    p.add_argument(
        "name",
        nargs="?",
        default=DEFAULT_FACE,
        help=f"a built-in face or talker, a talker spec, or a face/talker/rig TOML (default: "
        f"{DEFAULT_FACE})",
    )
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
        "--face",
        default=None,
        help=f"built-in face name or a face/rig TOML (default: {DEFAULT_FACE})",
    )
    p.add_argument("--rig", type=Path, default=None, help="a rig TOML (instead of --face)")
    p.add_argument("--view", default="front", help="front, three-quarter, profile or mouth")
    p.add_argument("--phoneme", default=None, help="hold this phoneme's target (ARPAbet, e.g. AA)")
    p.add_argument(
        "--expression",
        metavar="NAME[:WEIGHT]",
        default=None,
        help="add an expression (happiness ... or an action unit, AU12) at WEIGHT 0..1; "
        "join layers with +",
    )
    p.add_argument(
        "--size", type=size_arg, default=(640, 480), help="WIDTHxHEIGHT, even (default 640x480)"
    )
    p.add_argument("--gl", choices=("auto", "egl", "osmesa"), default=None, help="OpenGL platform")
    p.add_argument(
        "--antialias", choices=("ssaa2", "msaa4", "none"), default="ssaa2", help="(default ssaa2)"
    )
    p.add_argument("--lighting", default="studio", help="lighting preset (default studio)")
    p.add_argument("--background", default="grey18", help="background preset (default grey18)")
    p.add_argument("-o", "--output", required=True, type=Path, help="the PNG to write (sRGB)")
    return {"face": _face, "rig": _rig, "check-rig": _check_rig, "still": _still}


def _face(args) -> int:
    from stimuli.face.params import list_presets

    if args.list:
        for name, description in list_presets():
            print(f"{name:<14} {description}")
        return 0
    import numpy as np

    from stimuli.face.loader import load_face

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
    from stimuli.face.talker import is_talker, talker_of

    if is_talker(args.name):
        t = talker_of(args.name)
        ancestry = ", ".join(f"{a} {w:.2f}" for a, w in t.ancestry)
        print(f"  talker: sex {t.sex:g} (0 female .. 1 male), age {t.age:g} years, {ancestry}")
        print(f"  build: muscle {t.muscle:g}, weight {t.weight:g}, proportions {t.proportions:g}")
        shape = ", ".join(f"{k} {v:+g}" for k, v in t.shape) or "the base"
        print(f"  shape: {shape}; skin {t.skin}, eyes {t.eyes}, hair {t.hair}, seed {t.seed}")
        print(f"  spec: {t.spec()}")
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
    from stimuli.face.rigfile import make_rig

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
    for what, path in (("rig", rig), ("mesh", mesh)):
        if path is not None and not path.is_file():
            raise LipstimError(
                f"no {what} file {path}; make a rig with lipstim rig MESH --landmarks FILE -o RIG"
            )
    findings = check_rig(rig, mesh)
    for line in findings:
        print(line)
    errors = sum(line.startswith("error") for line in findings)
    if errors:  # the findings are the report (stdout); one line on stderr says it failed
        print(f"lipstim: error: {rig}: {errors} problem(s), listed above", file=sys.stderr)
        return 1
    if not args.quiet:
        print(f"{rig}: rig OK ({len(findings)} warnings)")
    return 0


def _still(args) -> int:
    from stimuli.designs.pipeline.outputs import coded_output
    from stimuli.encode.frames import write_png
    from stimuli.face.expressions import combine, expression_values, parse_expression
    from stimuli.face.loader import face_data, load_face
    from stimuli.render.renderer import FaceRenderer

    if args.rig is not None and args.face is not None:
        raise LipstimError("give --face or --rig, not both")
    face_ref = str(args.rig) if args.rig is not None else (args.face or DEFAULT_FACE)
    face = load_face(face_ref)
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
        expression = parse_expression(args.expression)
        if any(layer.start is not None for layer in expression.layers):
            raise LipstimError(f"--expression '{args.expression}': a still has no time; give "
                               "NAME[:WEIGHT] layers without @START-END")  # fmt: skip
        for layer in expression.layers:
            values = combine(values, expression_values(layer.name, face.channels, layer.weight))
    if args.output.suffix.lower() != ".png":
        raise LipstimError(f"output '{args.output}' must end in .png")
    with FaceRenderer(
        face.parts,
        view=args.view,
        size=args.size,
        backend=args.gl,
        antialias=args.antialias,
        outputs=[coded_output("still", "srgb", "uint8")],
        landmarks=face.landmarks,
        lighting=args.lighting,
        background=args.background,
        face_table=dict(face_data(face_ref).data),
    ) as r:
        image = r.render(face.pose(values))
        meta = {
            "lipstim:face": face.name,
            "lipstim:face_source": face.origin,
            "lipstim:view": args.view,
            "lipstim:renderer": r.gl_renderer,
            "lipstim:antialias": args.antialias,
            "lipstim:lighting": args.lighting,
            "lipstim:background": args.background,
            "lipstim:version": version(),
        }
    meta["lipstim:pose"] = json.dumps(
        {k: round(v, 4) for k, v in values.items() if v}, sort_keys=True
    )
    args.output.parent.mkdir(parents=True, exist_ok=True)
    write_png(args.output, image, meta)
    if not args.quiet:
        print(f"wrote {args.output} ({args.size[0]}x{args.size[1]}, {face.name}, {args.view})")
    return 0
