"""Frame time of ``Face.pose`` on the built-in face, with and without the contact constraints.

Run from the repository root:  python benchmarks/bench_face_pose.py [--frames N] [--rounds R]

Poses N random frames (orbicularis_oris 0..1, risorius 0..0.7, jaw -2..25 deg, lip_closure
0..1) R times, alternating a face without contact (``contact=None``) and the shipped one, and
prints the median milliseconds per pose of each (median over rounds of per-round medians).
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from stimuli.face.loader import load_face  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    face = load_face()
    bare = dataclasses.replace(face, contact=None)
    rng = np.random.default_rng(0)
    frames = []
    for _ in range(args.frames):
        ris = rng.uniform(0.0, 0.7)
        frames.append(
            {
                "orbicularis_oris": rng.uniform(0.0, 1.0),
                "risorius_l": ris,
                "risorius_r": ris,
                "jaw_deg": rng.uniform(-2.0, 25.0),
                "lip_closure": rng.uniform(0.0, 1.0),
            }
        )

    def run(f) -> float:
        times = []
        for values in frames:
            t = time.perf_counter()
            f.pose(values)
            times.append(time.perf_counter() - t)
        return statistics.median(times) * 1e3

    without, with_ = [], []
    for _ in range(args.rounds):
        without.append(run(bare))
        with_.append(run(face))
    a, b = statistics.median(without), statistics.median(with_)
    print(f"skin vertices: {len(face.parts['skin'].vertices)}")
    print(f"Face.pose without contact: {a:.3f} ms; with contact: {b:.3f} ms (+{b - a:.3f} ms)")


if __name__ == "__main__":
    main()
