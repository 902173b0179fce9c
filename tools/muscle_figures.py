"""Regenerate the muscle-model figures in docs/figures/muscles/ (matplotlib, Agg backend).

Run from the repository root:  python tools/muscle_figures.py [--out DIR]

Figures (paper numbers refer to Waters 1987):
  zone.png                  the linear muscle's zone of influence and its constants
  fig4_muscle_3d.png        a linear muscle on a curved 3-D grid (Fig. 4)
  fig6_flat_grid_E1.png     the same on a flat grid, E = 1 (Fig. 6)
  fig7_flat_grid_E10.png    the same, E = 10 (Fig. 7)
  fig8_sphincter_circular.png, fig9_sphincter_elliptical.png   (Figs. 8, 9)
  ramps.png                 the fall-off ramps and the flat-grid field each gives
  methods.png               waters1987 vs parke-waters-1996 along the axis, and the wide-zone overshoot
  clamp.png                 the smooth mobility clamp
Constants as in the paper: Omega = 35 deg, Rs = 7 mm, Rf = 14 mm, K = 0.75; activation 1.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Arc, Wedge  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from stimuli.muscles import RAMPS, LinearMuscle, SphincterMuscle  # noqa: E402
from stimuli.muscles.mobility import smooth_clamp  # noqa: E402

OMEGA, RS, RF, K = 35.0, 7.0, 14.0, 0.75
V1 = np.array([0.0, 0.0, 0.0])
V2 = np.array([10.0, 0.0, 0.0])
DPI = 100
REST = dict(color="0.8", lw=0.5)
MOVED = dict(color="tab:blue", lw=0.7)


def paper_muscle(elasticity: float = 1.0, interpolant: str = "cosine", zone: float = OMEGA):
    return LinearMuscle(V1, V2, zone, RS, RF, K, elasticity, interpolant)


def grid_lines(xs: np.ndarray, ys: np.ndarray, step: int = 1) -> list[np.ndarray]:
    """Polylines (each (k, 3)) of a grid in the z = 0 plane: rows and columns, finely sampled."""
    fine_x = np.linspace(xs[0], xs[-1], 200)
    fine_y = np.linspace(ys[0], ys[-1], 200)
    lines = [np.c_[fine_x, np.full_like(fine_x, y), np.zeros_like(fine_x)] for y in ys[::step]]
    lines += [np.c_[np.full_like(fine_y, x), fine_y, np.zeros_like(fine_y)] for x in xs[::step]]
    return lines


def draw_grid(ax, lines, deform, rest_style=REST, moved_style=MOVED) -> None:
    for ln in lines:
        ax.plot(ln[:, 0], ln[:, 1], **rest_style)
    for ln in lines:
        q = deform(ln)
        ax.plot(q[:, 0], q[:, 1], **moved_style)


def mark_zone(ax, zone: float = OMEGA) -> None:
    for r in (RS, RF):
        ax.add_patch(
            Arc((0, 0), 2 * r, 2 * r, theta1=-zone, theta2=zone, color="tab:red", lw=0.8, ls="--")
        )
    for s in (-1, 1):
        a = math.radians(s * zone)
        ax.plot([0, RF * math.cos(a)], [0, RF * math.sin(a)], color="tab:red", lw=0.8, ls="--")
    ax.annotate("", xy=V2[:2], xytext=V1[:2], arrowprops=dict(arrowstyle="->", color="k", lw=1.2))
    ax.plot(*V1[:2], "ko", ms=4)
    ax.text(-0.6, -1.2, "V1", fontsize=8)
    ax.text(V2[0] - 0.5, 0.5, "V2", fontsize=8)


def flat_muscle(path: Path, elasticity: float, title: str) -> None:
    m = paper_muscle(elasticity)
    fig, ax = plt.subplots(figsize=(5.2, 4.6), dpi=DPI)
    lines = grid_lines(np.arange(-4, 18.01, 1.0), np.arange(-11, 11.01, 1.0))
    draw_grid(ax, lines, lambda p: m.displace(p, 1.0))
    mark_zone(ax)
    ax.set_aspect("equal")
    ax.set_xlim(-4.5, 18.5)
    ax.set_ylim(-11.5, 11.5)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def zone_schematic(path: Path) -> None:
    fig, ax = plt.subplots(figsize=(5.2, 4.0), dpi=DPI)
    ax.add_patch(Wedge((0, 0), RF, -OMEGA, OMEGA, color="tab:orange", alpha=0.15))
    ax.add_patch(Wedge((0, 0), RS, -OMEGA, OMEGA, color="tab:orange", alpha=0.2))
    mark_zone(ax)
    ax.add_patch(Arc((0, 0), 8, 8, theta1=0, theta2=OMEGA, color="k", lw=0.8))
    ax.text(4.3, 1.1, "Ω", fontsize=10)
    ax.text(RS * 0.78, -RS * 0.72, "Rs", fontsize=9, color="tab:red")
    ax.text(RF * 0.8, -RF * 0.68, "Rf", fontsize=9, color="tab:red")
    p = np.array([9.0, 3.5])
    ax.plot(*p, "s", color="tab:blue", ms=4)
    ax.plot([0, p[0]], [0, p[1]], color="tab:blue", lw=0.8)
    ax.text(p[0] + 0.3, p[1] + 0.3, "p  (D = |p − V1|, angle μ)", fontsize=8, color="tab:blue")
    q = V1[:2] + (1 - K * 0.35) * p  # illustrative move toward V1
    ax.annotate("", xy=q, xytext=p, arrowprops=dict(arrowstyle="->", color="tab:blue"))
    ax.set_aspect("equal")
    ax.set_xlim(-2, 16)
    ax.set_ylim(-9.5, 9.5)
    ax.set_title("Linear muscle: zone of influence (Ω = 35°, Rs = 7, Rf = 14 mm)", fontsize=9)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def muscle_3d(path: Path) -> None:
    # a curved sheet z = -((x - 7)^2 + y^2)/60 (mm); the muscle lies along it from V1 to V2
    def sheet(x, y):
        return -((x - 7.0) ** 2 + y**2) / 60.0

    v1 = np.array([0.0, 0.0, sheet(0.0, 0.0) - 1.0])  # bony end just under the skin
    v2 = np.array([10.0, 0.0, sheet(10.0, 0.0)])
    m = LinearMuscle(v1, v2, OMEGA, RS, RF, K)
    xs, ys = np.arange(-4, 18.01, 1.0), np.arange(-11, 11.01, 1.0)
    fig = plt.figure(figsize=(5.6, 4.6), dpi=DPI)
    ax = fig.add_subplot(projection="3d")
    lines = grid_lines(xs, ys)
    for ln in lines:
        ln[:, 2] = sheet(ln[:, 0], ln[:, 1])
        ax.plot(ln[:, 0], ln[:, 1], ln[:, 2] - 4.0, color="0.6", lw=0.4)  # rest, drawn 4 mm lower
    for ln in lines:
        q = m.displace(ln, 1.0)
        ax.plot(q[:, 0], q[:, 1], q[:, 2], **MOVED)
    ax.plot(*np.c_[v1, v2], color="k", lw=1.5)
    ax.scatter(*v1, color="k", s=10)
    ax.text(*v1, " V1", fontsize=8)
    ax.text(*v2, " V2", fontsize=8)
    ax.view_init(elev=58, azim=-70)
    ax.set_xlabel("x (mm)", fontsize=8)
    ax.set_ylabel("y (mm)", fontsize=8)
    ax.set_zlabel("z (mm)", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.set_title(
        "Linear muscle on a curved 3-D grid (Ω 35°, Rs 7, Rf 14, K 0.75, E 1, a = 1);\n"
        "blue: deformed; grey: rest, drawn 4 mm lower",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def sphincter(path: Path, semi_axes: tuple[float, float], title: str) -> None:
    s = SphincterMuscle((0, 0, 0), semi_axes, 0.5)
    lim = max(semi_axes) * 1.3
    fig, ax = plt.subplots(figsize=(5.0, 4.6), dpi=DPI)
    lines = grid_lines(np.linspace(-lim, lim, 27), np.linspace(-lim, lim, 27))
    draw_grid(ax, lines, lambda p: s.displace(p, 1.0))
    t = np.linspace(0, 2 * np.pi, 200)
    ax.plot(semi_axes[0] * np.cos(t), semi_axes[1] * np.sin(t), color="tab:red", lw=0.8, ls="--")
    ax.set_aspect("equal")
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def ramps(path: Path) -> None:
    names = sorted(RAMPS, key=["cosine", "linear", "smoothstep", "gaussian"].index)
    fig = plt.figure(figsize=(8.0, 6.4), dpi=DPI)
    ax0 = fig.add_subplot(2, 3, 1)
    x = np.linspace(0, 1, 200)
    for n in names:
        ax0.plot(x, RAMPS[n](x), label=n)
    ax0.set_xlabel("x")
    ax0.set_ylabel("f(x)")
    ax0.set_title("ramps f(x), f(0)=1, f(1)=0", fontsize=9)
    ax0.legend(fontsize=7)
    ax1 = fig.add_subplot(2, 3, 4)
    d = np.linspace(0, RF * 1.05, 300)
    for n in names:
        m = paper_muscle(interpolant=n)
        pts = np.c_[d, np.zeros_like(d), np.zeros_like(d)]
        ax1.plot(d, np.linalg.norm(m.field(pts), axis=1), label=n)
    ax1.axvline(RS, color="0.6", lw=0.6, ls=":")
    ax1.set_xlabel("D on the axis (mm)")
    ax1.set_ylabel("|move| at a = 1 (mm)")
    ax1.set_title("radial profile", fontsize=9)
    lines = grid_lines(np.arange(-4, 18.01, 1.0), np.arange(-11, 11.01, 1.0), step=1)
    for i, n in enumerate(names):
        ax = fig.add_subplot(2, 3, [2, 3, 5, 6][i])
        m = paper_muscle(interpolant=n)
        draw_grid(ax, lines, lambda p, m=m: m.displace(p, 1.0))
        mark_zone(ax)
        ax.set_aspect("equal")
        ax.set_xlim(-4.5, 18.5)
        ax.set_ylim(-11.5, 11.5)
        ax.set_title(f'interpolant="{n}"', fontsize=9)
        ax.tick_params(labelsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def methods(path: Path) -> None:
    d = np.linspace(0, RF * 1.05, 300)
    pts = np.c_[d, np.zeros_like(d), np.zeros_like(d)]
    fig, axes = plt.subplots(1, 2, figsize=(8.0, 3.4), dpi=DPI)
    for zone, ls in ((35.0, "-"), (80.0, "--")):
        m = paper_muscle(zone=zone)
        for method, color in (("waters1987", "tab:blue"), ("parke-waters-1996", "tab:orange")):
            q = m.displace(pts, 1.0, method=method)
            label = f"{method}, Ω={zone:g}°"
            if method == "waters1987" and zone == 80.0:
                label += " (on the axis, = Ω 35°)"
            axes[0].plot(d, q[:, 0] - d, color=color, ls=ls, label=label)
    axes[0].plot(d, -d, color="0.5", lw=0.7, ls=":", label="move to V1 (x' = 0)")
    axes[0].set_ylim(-25, 1)
    axes[0].set_xlabel("D on the axis (mm)")
    axes[0].set_ylabel("x' − x at a = 1 (mm)")
    axes[0].legend(fontsize=6.5)
    axes[0].set_title("along the axis: below the dotted line = past V1", fontsize=9)
    m = paper_muscle(zone=80.0)
    lines = grid_lines(np.arange(-4, 18.01, 1.0), np.arange(-11, 11.01, 1.0))
    draw_grid(axes[1], lines, lambda p: m.displace(p, 0.3, method="parke-waters-1996"))
    mark_zone(axes[1], zone=80.0)
    axes[1].set_aspect("equal")
    axes[1].set_xlim(-20, 18.5)
    axes[1].set_ylim(-14, 14)
    axes[1].set_title("parke-waters-1996, Ω = 80°, a = 0.3: folds past V1", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def clamp(path: Path) -> None:
    b = 10.0
    m = np.linspace(0, 30, 400)
    f = smooth_clamp(np.c_[m, np.zeros_like(m), np.zeros_like(m)], np.full_like(m, b))[:, 0]
    fig, ax = plt.subplots(figsize=(4.6, 3.4), dpi=DPI)
    ax.plot(m, m, color="0.7", lw=0.8, ls=":", label="no clamp")
    ax.plot(m, f, color="tab:blue", label="smooth clamp")
    ax.axhline(b, color="tab:red", lw=0.8, ls="--", label="bound")
    ax.axvline(b / 1.5, color="0.6", lw=0.6, ls=":", label="knee = bound / 1.5")
    ax.set_xlabel("|summed displacement| (mm)")
    ax.set_ylabel("|clamped| (mm)")
    ax.set_ylim(0, 15)
    ax.legend(fontsize=7)
    ax.set_title("Degrees of mobility: clamp for a node with bound 10 mm", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "figures" / "muscles")
    out = ap.parse_args().out
    out.mkdir(parents=True, exist_ok=True)
    plt.rcParams.update({"font.size": 8, "savefig.dpi": DPI})
    zone_schematic(out / "zone.png")
    muscle_3d(out / "fig4_muscle_3d.png")
    flat_muscle(
        out / "fig6_flat_grid_E1.png", 1.0, "Flat grid, Ω 35°, Rs 7, Rf 14, K 0.75, E 1, a = 1"
    )
    flat_muscle(
        out / "fig7_flat_grid_E10.png", 10.0, "Flat grid, Ω 35°, Rs 7, Rf 14, K 0.75, E 10, a = 1"
    )
    sphincter(
        out / "fig8_sphincter_circular.png",
        (12.0, 12.0),
        "Circular sphincter, L = 12 mm, T 0.5, E 1, a = 1",
    )
    sphincter(
        out / "fig9_sphincter_elliptical.png",
        (16.0, 8.0),
        "Elliptical sphincter, 16 × 8 mm, T 0.5, E 1, a = 1",
    )
    ramps(out / "ramps.png")
    methods(out / "methods.png")
    clamp(out / "clamp.png")
    for p in sorted(out.glob("*.png")):
        print(
            f"{p.relative_to(ROOT) if p.is_relative_to(ROOT) else p}  {p.stat().st_size // 1024} KB"
        )


if __name__ == "__main__":
    main()
