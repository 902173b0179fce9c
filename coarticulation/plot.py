"""Plots of tracks over time, with the phoneme tier under the curves (matplotlib, Agg).

matplotlib is imported only when a plot is drawn.  Figures are built on
``matplotlib.figure.Figure`` with the Agg canvas (no pyplot state), and PNGs carry no
software or date metadata, so the same tracks give the same bytes.
"""

from __future__ import annotations

import os
from pathlib import Path

from coarticulation.tracks import Tracks
from visemes.errors import LipstimError
from visemes.segments import SILENCE

# The jaw (degrees) is drawn in its own panel; every other channel with the activations.
JAW = "jaw_deg"


def _panels(tracks: Tracks, channels: list[str] | None) -> list[tuple[str, list[str]]]:
    names = list(tracks.channels) if channels is None else list(channels)
    for name in names:
        if name not in tracks.channels:
            raise LipstimError(
                f"no channel '{name}' to plot; channels: {', '.join(tracks.channels)}"
            )
    # Mirror-image pairs (x_l, x_r) with identical tracks are drawn once, as "x".
    shown = []
    for name in names:
        if name.endswith("_r") and name[:-2] + "_l" in names:
            left, right = tracks.channel(name[:-2] + "_l"), tracks.channel(name)
            if (left == right).all():
                continue
        shown.append(name)
    jaw = [n for n in shown if n == JAW]
    rest = [n for n in shown if n != JAW]
    return [(p, c) for p, c in (("jaw (deg)", jaw), ("activation", rest)) if c]


def _label(tracks: Tracks, name: str) -> str:
    if name.endswith("_l") and name[:-2] + "_r" in tracks.channels:
        if (tracks.channel(name) == tracks.channel(name[:-2] + "_r")).all():
            return name[:-2] + " (l = r)"
    return name


def draw_tracks(axes_curves: list, ax_tier, tracks: Tracks, channels=None, title=None) -> None:
    """Draw ``tracks`` on existing matplotlib axes: one curve panel per entry of
    ``axes_curves`` (jaw, then activations) and the phoneme tier on ``ax_tier``."""
    t = tracks.times
    panels = _panels(tracks, channels)
    for ax, (ylabel, names) in zip(axes_curves, panels, strict=False):
        for name in names:
            ax.plot(t, tracks.channel(name), label=_label(tracks, name), lw=1.4)
        ax.set_ylabel(ylabel)
        ax.grid(True, lw=0.3, alpha=0.5)
        ax.legend(fontsize=7, loc="upper right", frameon=False)
        for seg in tracks.segments:
            ax.axvline(seg.start, color="0.8", lw=0.6, zorder=0)
    if title and axes_curves:
        axes_curves[0].set_title(title, fontsize=10)
    for seg in tracks.segments:
        shade = "0.93" if seg.symbol == SILENCE else "0.82"
        ax_tier.axvspan(seg.start, seg.end, color=shade, ec="0.4", lw=0.6)
        ax_tier.text(seg.midpoint, 0.5, seg.label, ha="center", va="center", fontsize=8)
    ax_tier.set_yticks([])
    ax_tier.set_ylim(0, 1)
    ax_tier.set_xlim(t[0], float(tracks.n_frames / tracks.fps))
    ax_tier.set_xlabel("time (s)")


def plot_tracks(
    tracks: Tracks,
    path: str | Path,
    channels: list[str] | None = None,
    title: str | None = None,
    size: tuple[float, float] = (8.0, 5.0),
    dpi: int = 110,
) -> Path:
    """Write a PNG of ``tracks`` (atomically): curves over time, the phoneme tier under them."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    path = Path(path)
    n = len(_panels(tracks, channels))
    fig = Figure(figsize=size, dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(n + 1, 1, sharex=True, height_ratios=[3] * n + [0.6])
    axes = list(axes) if n else [axes]
    title = title or f"{' '.join(s.label for s in tracks.segments)}  ({tracks.method})"
    draw_tracks(axes[:n], axes[n], tracks, channels, title)
    tmp = path.with_name(f".{path.name}.partial-{os.getpid()}")
    try:
        fig.savefig(tmp, format="png", metadata={"Software": None})
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path
