"""Print the articulatory facts of docs/coarticulation.md, measured on the posed default face,
for every blending method (the numbers behind tests/coarticulation/test_coart_facts.py).

Run from the repository root:  python tools/coarticulation_facts.py [--fps 30] [--rate 1]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from coarticulation.blending import make_tracks, methods  # noqa: E402
from stimuli.face import measures as m  # noqa: E402
from stimuli.face.loader import load_face  # noqa: E402
from visemes.parse import segments_from_input  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--fps", default="30")
    ap.add_argument("--rate", type=float, default=1.0)
    args = ap.parse_args()
    face = load_face()

    def during(text, symbol, measure, method, which=0):
        tracks = make_tracks(segments_from_input(text, rate=args.rate), fps=args.fps, method=method)
        seg = [s for s in tracks.segments if s.symbol == symbol][which]
        frames = np.flatnonzero((tracks.times >= seg.start) & (tracks.times < seg.end))
        return np.array([measure(face, face.pose(tracks.frame(int(n)))) for n in frames])

    def everywhere(text, method):
        tracks = make_tracks(segments_from_input(text, rate=args.rate), fps=args.fps, method=method)
        return min(
            m.min_lip_gap_mm(face, face.pose(tracks.frame(n))) for n in range(tracks.n_frames)
        )

    print(f"fps {args.fps}, rate {args.rate}; every number measured on the posed default face")
    for method in methods():
        print(f"\n== {method}")
        for v in "aiu":
            text = f"{v}/b/{v}"
            ap_b = during(text, "B", m.lip_aperture_mm, method).min()
            print(
                f"  /{text}/: min aperture during /b/ {ap_b:.3f} mm; "
                f"min inner-lip gap anywhere {everywhere(text, method):.4f} mm"
            )
        a = max(during("a/b/a", "AA", m.lip_aperture_mm, method, w).max() for w in (0, 1))
        print(f"  /a/ in /aba/ opens {a:.2f} mm")
        w = {t: during(t, "K", m.lip_width_mm, method).mean() for t in ("a/k/u", "a/k/i")}
        w |= {t: during(t, "K", m.lip_width_mm, method).mean() for t in ("u/k/a", "i/k/a")}
        ant = 100 * (w["a/k/i"] - w["a/k/u"]) / w["a/k/i"]
        car = 100 * (w["i/k/a"] - w["u/k/a"]) / w["i/k/a"]
        print(
            f"  /k/ width: aku {w['a/k/u']:.2f}, aki {w['a/k/i']:.2f} mm (anticipatory "
            f"{ant:.1f} %); uka {w['u/k/a']:.2f}, ika {w['i/k/a']:.2f} mm (carry-over {car:.1f} %)"
        )
        jaw = {
            v: during(f"{v}/b/{v}", s, m.jaw_deg, method).max()
            for v, s in (("a", "AA"), ("e", "EH"), ("i", "IY"))
        }
        print(
            f"  peak jaw in /VbV/: a {jaw['a']:.2f}, e {jaw['e']:.2f}, i {jaw['i']:.2f} deg "
            f"(a - i = {jaw['a'] - jaw['i']:.2f})"
        )
        k = (
            during("a/k/a", "K", m.jaw_deg, method).mean(),
            during("i/k/i", "K", m.jaw_deg, method).mean(),
        )
        print(f"  jaw during /k/: aka {k[0]:.2f}, iki {k[1]:.2f} deg")
        s_, t_ = (
            during("a/s/a", "S", m.jaw_deg, method).mean(),
            during("a/t/a", "T", m.jaw_deg, method).mean(),
        )
        print(f"  jaw during /s/ in asa {s_:.2f} deg, /t/ in ata {t_:.2f} deg")
        pr = [during(t, "S", m.lip_protrusion_mm, method).mean() for t in ("s/t/u", "s/t/a")]
        print(f"  protrusion during /s/: stu {pr[0]:.2f} mm, sta {pr[1]:.2f} mm")
        f = min(during(t, s, m.lip_to_incisor_mm, method).min() for t, s in (("a/f/a", "F"),))
        th = during("a/th/a", "TH", m.tongue_tip_mm, method).max()
        print(f"  /f/: lower lip to upper incisor {f:.2f} mm; /th/: tongue tip {th:.2f} mm")


if __name__ == "__main__":
    main()
