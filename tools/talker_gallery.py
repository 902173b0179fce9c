"""The shipped talkers side by side, for docs/faces.md (docs/figures/faces/talkers.png).

One column per talker; rows: front view at rest, holding /AA/ and /UW/ (the shipped targets,
visemes/data/targets.toml), and the three-quarter and profile views at rest.  Rendered
through lipstim's own renderer (sRGB, studio lighting, ssaa2), as stimuli are.  Run from the
repository root:

    python tools/talker_gallery.py [--out docs/figures/faces/talkers.png] [--tile 200x200]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

ROWS = (("front", None, "rest"), ("front", "AA", "/AA/"), ("front", "UW", "/UW/"),
        ("three-quarter", None, "3/4"), ("profile", None, "profile"))  # fmt: skip


def main() -> None:
    from PIL import Image, ImageDraw

    from stimuli.designs.pipeline.outputs import coded_output
    from stimuli.face.loader import face_data, load_face
    from stimuli.face.params import face_names
    from stimuli.face.talker import is_talker
    from stimuli.render.renderer import FaceRenderer
    from visemes.targets import load_targets

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("docs/figures/faces/talkers.png"))
    ap.add_argument("--tile", default="200x200")
    ap.add_argument("--faces", default=None, help="comma-separated faces (default: the talkers)")
    args = ap.parse_args()
    tw, th = (int(v) for v in args.tile.split("x"))
    names = args.faces.split(",") if args.faces else [n for n in face_names() if is_talker(n)]
    targets = load_targets()
    srgb = [coded_output("srgb", "srgb", "uint8")]
    sheet = Image.new("RGB", (len(names) * tw, len(ROWS) * th + 16), (40, 40, 40))
    for i, name in enumerate(names):
        face = load_face(name)
        for view in dict.fromkeys(v for v, _, _ in ROWS):
            with FaceRenderer(face.parts, view=view, size=(tw, th), outputs=srgb,
                              landmarks=face.landmarks,
                              face_table=dict(face_data(name).data)) as r:  # fmt: skip
                for j, (v, phoneme, label) in enumerate(ROWS):
                    if v != view:
                        continue
                    values = dict(targets[phoneme].values) if phoneme else {}
                    img = Image.fromarray(r.render(face.pose(values)))
                    ImageDraw.Draw(img).text((4, 2), label, fill=(235, 235, 235))
                    sheet.paste(img, (i * tw, 16 + j * th))
        ImageDraw.Draw(sheet).text((i * tw + 4, 2), name, fill=(235, 235, 235))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    sheet.save(args.out, optimize=True)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
