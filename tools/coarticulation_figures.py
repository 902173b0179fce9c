"""Regenerate the coarticulation figures in docs/figures/coarticulation/ (matplotlib, Agg).

Run from the repository root:  python tools/coarticulation_figures.py [--out DIR]

Figures:
  tracks_waters-parke.png         /aba/ /aku/ /aki/ tracks of the default method
  tracks_cohen-massaro-1993.png   the same with Cohen & Massaro's dominance functions
  measured_aku_aki.png            lip width and aperture measured on the posed default face
                                  during /aku/ and /aki/, both methods (anticipatory rounding)
  dominance.png                   the dominance functions of /a k u/ for the lips and the jaw
All tracks at 100 fps (so the curves are smooth), default durations, rate 1.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from coarticulation.blending import make_tracks, methods  # noqa: E402
from coarticulation.cohen_massaro1993 import alpha_of, dominance, load_params  # noqa: E402
from coarticulation.plot import draw_tracks  # noqa: E402
from visemes.parse import segments_from_input  # noqa: E402

TOKENS = ("a/b/a", "a/k/u", "a/k/i")
DPI = 110


def save(fig: Figure, path: Path) -> None:
    fig.savefig(path, format="png", metadata={"Software": None})
    print(f"wrote {path}")


def tracks_figure(method: str, out: Path) -> None:
    fig = Figure(figsize=(12, 5.2), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, len(TOKENS), sharex="col", sharey="row", height_ratios=[3, 3, 0.6])
    for col, text in enumerate(TOKENS):
        tracks = make_tracks(segments_from_input(text), fps="100", method=method)
        draw_tracks(
            [axes[0][col], axes[1][col]], axes[2][col], tracks, title=f"/{text}/  ({method})"
        )
        if col:
            for row in range(2):
                axes[row][col].set_ylabel("")
    save(fig, out / f"tracks_{method}.png")


def measured_figure(out: Path) -> None:
    from stimuli.face.loader import load_face
    from stimuli.face.measures import measure_tracks

    face = load_face()
    fig = Figure(figsize=(11, 5.0), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, 2, sharex=True, sharey="row", height_ratios=[3, 3, 0.6])
    for col, method in enumerate(methods()):
        for text, style in (("a/k/u", "-"), ("a/k/i", "--")):
            tracks = make_tracks(segments_from_input(text), fps="100", method=method)
            rows = measure_tracks(tracks, face)
            t = [r["time"] for r in rows]
            axes[0][col].plot(t, [r["lip_width_mm"] for r in rows], style, label=f"/{text}/")
            axes[1][col].plot(t, [r["lip_aperture_mm"] for r in rows], style, label=f"/{text}/")
        k = next(s for s in tracks.segments if s.symbol == "K")
        for row in range(2):
            axes[row][col].axvspan(k.start, k.end, color="0.9", zorder=0)
            axes[row][col].grid(True, lw=0.3, alpha=0.5)
            axes[row][col].legend(fontsize=8, frameon=False)
        axes[0][col].set_title(f"measured on the posed face ({method})", fontsize=10)
        # The phoneme tier: both tokens have the same timing.
        for seg in tracks.segments:
            axes[2][col].axvspan(seg.start, seg.end, color="0.85", ec="0.4", lw=0.6)
            label = "K" if seg.symbol == "K" else ("V" if seg.symbol == "IY" else seg.label)
            axes[2][col].text(seg.midpoint, 0.5, label, ha="center", va="center", fontsize=8)
        axes[2][col].set_yticks([])
        axes[2][col].set_xlabel("time (s)")
    axes[0][0].set_ylabel("lip width (mm)")
    axes[1][0].set_ylabel("lip aperture (mm)")
    save(fig, out / "measured_aku_aki.png")


def dominance_figure(out: Path) -> None:
    import numpy as np

    from coarticulation.context import parse_context
    from coarticulation.rules import load_rules
    from visemes.inventory import load_inventory
    from visemes.targets import load_targets

    inventory = load_inventory()
    targets = load_targets()
    plan = parse_context(segments_from_input("a/k/u"), targets, load_rules("rules", targets))
    p = load_params({}, tuple(plan.groups))
    t = np.linspace(0, plan.shapes[-1].segment.end, 1200)
    fig = Figure(figsize=(10, 5.0), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 1, sharex=True)
    for ax, (channel, group) in zip(
        axes, (("orbicularis_oris", "lips"), ("jaw_deg", "jaw")), strict=True
    ):
        g = p["groups"][group]
        for s in plan.shapes:
            vowel = not s.is_silence and inventory[s.segment.symbol].is_vowel
            cls = "silence" if s.is_silence else ("vowel" if vowel else "consonant")
            alpha = (
                p["silence_alpha"]
                if s.is_silence
                else float(alpha_of(s.dominance[channel], g["alpha_max"]))
            )
            d = dominance(
                t - s.segment.midpoint, alpha, g[cls]["anticipatory"], g[cls]["carryover"], p["c"]
            )
            ax.plot(t, d, label=f"{s.segment.label} (α = {alpha:g})")
        ax.set_yscale("log")
        ax.set_ylim(1e-3, 2e3)
        ax.set_ylabel(f"D(t), {group}")
        ax.grid(True, lw=0.3, alpha=0.5)
        ax.legend(fontsize=7, frameon=False, ncol=5, loc="upper left")
        for s in plan.shapes:
            ax.axvline(s.segment.start, color="0.8", lw=0.6, zorder=0)
    axes[0].set_title("cohen-massaro-1993 dominance functions for /a k u/", fontsize=10)
    axes[1].set_xlabel("time (s)")
    save(fig, out / "dominance.png")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "figures" / "coarticulation")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for method in methods():
        tracks_figure(method, args.out)
    measured_figure(args.out)
    dominance_figure(args.out)


if __name__ == "__main__":
    main()
