"""Contact sheets of the built-in faces for docs/faces.md (docs/figures/faces/).

One sheet per preset: the four views at rest; the neutral face and the six basic emotions
(FACS prototypes, like Figs 16-22 of Waters 1987); the visemes /AA/ /IY/ /UW/ /M/ /F/ /TH/
in the mouth view, and a blink (both lids shut) in the front view.  Run from the repository root:

    python tools/face_gallery.py [--out docs/figures/faces] [--tile 224x168] [--faces human,...]

The visemes are the shipped targets (visemes/data/targets.toml), held; rendered through
lipstim's own renderer (sRGB, studio lighting, ssaa2), as stimuli are.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

PRESETS = ("human", "default", "adult_female", "adult_male", "child")
VIEWS = ("front", "three-quarter", "profile", "mouth")
VISEMES = ("AA", "IY", "UW", "M", "F", "TH")


def main() -> None:
    from PIL import Image, ImageDraw

    from stimuli.designs.pipeline.outputs import coded_output as output
    from stimuli.face.expressions import EMOTIONS, expression_values
    from stimuli.face.loader import face_data, load_face
    from stimuli.render.renderer import FaceRenderer
    from visemes.targets import load_targets

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("docs/figures/faces"))
    ap.add_argument("--tile", default="224x168")
    ap.add_argument("--faces", default=",".join(PRESETS), help="comma-separated faces")
    args = ap.parse_args()
    tw, th = (int(v) for v in args.tile.split("x"))
    srgb = [output("srgb", "srgb", "uint8")]
    targets = load_targets()
    args.out.mkdir(parents=True, exist_ok=True)
    cols = 1 + len(EMOTIONS)
    for name in args.faces.split(","):
        face = load_face(name)
        wanted = {
            (0, i): ("three-quarter" if v == "three-quarter" else v, {}, v)
            for i, v in enumerate(VIEWS)
        }
        wanted[(1, 0)] = ("front", {}, "neutral")
        for i, e in enumerate(EMOTIONS):
            wanted[(1, i + 1)] = ("front", expression_values(e, face.channels), e)
        for i, s in enumerate(VISEMES):
            wanted[(2, i)] = ("mouth", dict(targets[s].values), f"/{s}/")
        shut = {"eyelid_close_l": 1.0, "eyelid_close_r": 1.0}
        wanted[(2, len(VISEMES))] = ("front", shut, "blink")
        tiles = {}
        for view in VIEWS:  # one renderer at a time (EGL contexts share one display)
            with FaceRenderer(
                face.parts,
                view=view,
                size=(tw, th),
                outputs=srgb,
                landmarks=face.landmarks,
                face_table=dict(face_data(name).data),
            ) as r:
                for key, (v, values, label) in wanted.items():
                    if v == view:
                        img = Image.fromarray(r.render(face.pose(values)))
                        ImageDraw.Draw(img).text((4, 2), label, fill=(235, 235, 235))
                        tiles[key] = img
        rows = [[tiles[(j, i)] for i in range(cols) if (j, i) in tiles] for j in range(3)]
        sheet = Image.new("RGB", (cols * tw, len(rows) * th), (40, 40, 40))
        for j, row in enumerate(rows):
            for i, tile in enumerate(row):
                sheet.paste(tile, (i * tw, j * th))
        ImageDraw.Draw(sheet).text(
            (cols * tw - 150, 3 * th - 14), f"lipstim face: {name}", fill=(200, 200, 200)
        )
        path = args.out / f"{name}.png"
        sheet.save(path, optimize=True)
        print(f"wrote {path} ({path.stat().st_size // 1024} KiB)")


if __name__ == "__main__":
    main()
