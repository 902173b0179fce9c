"""Frame time of the muscle model: 20 muscles + jaw on 10k and 100k vertices.

Run from the repository root:  python benchmarks/bench_muscles.py [--runs N]

Prints the machine (CPU model from /proc/cpuinfo or platform.processor(), core count) and, for
each size and mode, the median milliseconds per ``MuscleModel.deform`` call over N frames with
random activations of all 20 muscles and a random jaw angle. The face is synthetic: the front
half of an ellipsoidal head (mm) with 18 linear muscles in mirrored pairs around the mouth, an
orbicularis oris and an orbicularis oculi sphincter, and a smooth jaw weight.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from machine import describe as machine  # benchmarks/machine.py

from stimuli.muscles import Jaw, LinearMuscle, MuscleModel, SphincterMuscle  # noqa: E402

HEAD = np.array([75.0, 100.0, 90.0])  # ellipsoid semi-axes, mm


def face(n: int) -> np.ndarray:
    """(n, 3) points on the front half (z > 0) of the head ellipsoid, roughly uniform."""
    k = np.arange(n) + 0.5
    y = 1.0 - 2.0 * k / n  # Fibonacci lattice on the unit sphere, then keep z > 0 by folding
    r = np.sqrt(1.0 - y * y)
    th = np.pi * (3.0 - np.sqrt(5.0)) * k
    p = np.c_[r * np.cos(th), y, np.abs(r * np.sin(th))]
    return p * HEAD


def surface(x: float, y: float, inset: float = 0.0) -> np.ndarray:
    """Point on the front of the ellipsoid above (x, y), moved ``inset`` mm inward."""
    z = HEAD[2] * np.sqrt(max(1.0 - (x / HEAD[0]) ** 2 - (y / HEAD[1]) ** 2, 0.0))
    return np.array([x, y, z - inset])


def rig() -> dict[str, LinearMuscle | SphincterMuscle]:
    # (name, attachment x, y, insertion x, y, zone, Rs, Rf, K)
    table = [
        ("zygomatic_major", 50, -5, 25, -45, 30, 20, 45, 0.6),
        ("zygomatic_minor", 35, -5, 15, -35, 25, 18, 38, 0.5),
        ("levator_labii", 20, -10, 10, -35, 25, 15, 32, 0.5),
        ("levator_anguli", 30, -20, 23, -40, 30, 12, 28, 0.5),
        ("depressor_anguli", 35, -85, 24, -50, 30, 20, 40, 0.6),
        ("depressor_labii", 20, -85, 10, -55, 30, 18, 36, 0.5),
        ("mentalis", 8, -85, 6, -60, 25, 14, 30, 0.4),
        ("buccinator", 55, -45, 25, -46, 25, 18, 38, 0.5),
        ("risorius", 60, -55, 25, -47, 25, 20, 42, 0.5),
    ]
    mus: dict[str, LinearMuscle | SphincterMuscle] = {}
    for name, ax, ay, ix, iy, zone, rs, rf, k in table:
        for side, s in (("l", 1.0), ("r", -1.0)):
            mus[f"{name}_{side}"] = LinearMuscle(
                surface(s * ax, ay, 6.0), surface(s * ix, iy, 2.0), zone, rs, rf, k, 1.0
            )
    mus["orbicularis_oris"] = SphincterMuscle(
        surface(0, -47), (28, 16), 0.5, 1.0, 6.0, None, depth=25.0
    )
    mus["orbicularis_oculi_l"] = SphincterMuscle(
        surface(32, 20), (22, 15), 0.4, 1.0, 0.0, None, depth=25.0
    )
    return mus


def jaw(rest: np.ndarray) -> Jaw:
    y = rest[:, 1]
    t = np.clip((-40.0 - y) / 25.0, 0.0, 1.0)  # 0 above the mouth, 1 from the chin down
    w = t * t * (3.0 - 2.0 * t)
    return Jaw((0.0, -20.0, -10.0), (1.0, 0.0, 0.0), w)


def bench(n: int, mode: str, runs: int) -> tuple[float, int]:
    rest = face(n)
    mus = rig()
    model = MuscleModel(rest, mus, jaw=jaw(rest), mode=mode)
    rng = np.random.default_rng(0)
    frames = [
        ({k: float(rng.uniform(0.0, 1.0)) for k in mus}, float(rng.uniform(0.0, 25.0)))
        for _ in range(runs + 3)
    ]
    for acts, deg in frames[:3]:  # warm-up
        model.deform(acts, deg)
    times = []
    for acts, deg in frames[3:]:
        t0 = time.perf_counter()
        model.deform(acts, deg)
        times.append(time.perf_counter() - t0)
    moved = int(np.count_nonzero(model.reach > 0))
    return 1e3 * statistics.median(times), moved


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=101, help="frames per measurement (median)")
    args = ap.parse_args()
    print(f"machine: {machine()}")
    print(f"20 muscles (18 linear + 2 sphincter) + jaw; median of {args.runs} frames")
    print(f"{'vertices':>9} {'mode':>11} {'ms/frame':>9} {'muscle-moved nodes':>19}")
    for n in (10_000, 100_000):
        for mode in ("summed", "sequential"):
            ms, moved = bench(n, mode, args.runs)
            print(f"{n:>9} {mode:>11} {ms:>9.3f} {moved:>19}")


if __name__ == "__main__":
    main()
