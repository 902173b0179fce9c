"""Whole-stimulus benchmark: what a user waits for, ``lipstim say`` end to end.

    PYTHONPATH=. .venv/bin/python benchmarks/bench_stimulus.py [--texts a/b/a,a/d/a]
        [--antialias msaa4,ssaa2] [--size 640x480] [--lead-ms 0,500] [--rounds 3]
        [--faces human,default]

Each stimulus is rendered and written as ``render_stimulus`` does it for ``lipstim say`` (the
MP4, its sidecar, tracks and TextGrid; no audio), with the face loaded and the level of
detail cached beforehand.  Reported per row, best of ``--rounds`` interleaved rounds: frames,
how many of them repeat the previous frame's pose (these are copied, not drawn), wall time,
frames per second and CPU time per frame (this process and ffmpeg).  Prints the machine it
ran on.  Nothing is asserted.
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path

import numpy as np
from machine import describe as machine  # benchmarks/machine.py


def cpu_seconds() -> float:
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def held_frames(text: str, settings, face) -> int:
    """Frames whose every part's positions equal the previous frame's."""
    from stimuli.designs.pipeline.stimulus import plan_timeline

    t = plan_timeline(text, settings)
    lo, hi = t.lead_in_frames, t.frame_count - t.lead_out_frames
    rest, prev, same = face.pose({}), None, 0
    for n in range(t.frame_count):
        p = face.pose(t.tracks.frame(n)) if lo <= n < hi else rest
        same += prev is not None and all(np.array_equal(p[k], prev[k]) for k in p)
        prev = p
    return same


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--texts", default="a/b/a,a/d/a")
    ap.add_argument("--antialias", default="msaa4,ssaa2")
    ap.add_argument("--size", default="640x480")
    ap.add_argument("--lead-ms", default="0,500")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--faces", default="human", help="comma-separated faces, interleaved")
    args = ap.parse_args()

    from stimuli.designs.pipeline.stimulus import Settings, render_stimulus
    from stimuli.face.loader import load_face

    size = tuple(int(v) for v in args.size.split("x"))
    faces = {name: load_face(name) for name in args.faces.split(",")}
    rows = [(text, aa, float(lead), f) for lead in args.lead_ms.split(",")
            for aa in args.antialias.split(",") for text in args.texts.split(",")
            for f in faces]  # fmt: skip
    print(f"machine   {machine()}")
    print(f"size      {size[0]}x{size[1]}, best of {args.rounds} interleaved rounds")
    best: dict[tuple, tuple] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds + 1):  # round 0 warms the level-of-detail cache
            for text, aa, lead, f in rows:
                s = Settings(size=size, antialias=aa, lead_in_ms=lead, lead_out_ms=lead, face=f)
                out = Path(tmp) / f"{text.replace('/', '')}_{aa}_{int(lead)}_{f}.mp4"
                c0, t0 = cpu_seconds(), time.perf_counter()
                sidecar = render_stimulus(text, out, s, face=faces[f])
                wall, cpu = time.perf_counter() - t0, cpu_seconds() - c0
                n = sidecar["frame_count"]
                key = (text, aa, lead, f)
                if r and (key not in best or wall < best[key][1]):
                    best[key] = (n, wall, cpu)
        print(f"{'face':<8} {'text':<8} {'aa':<6} {'lead ms':>7} {'frames':>6} {'held':>5} "
              f"{'wall s':>7} {'fps':>6} {'cpu ms/frame':>12}")  # fmt: skip
        for text, aa, lead, f in rows:
            n, wall, cpu = best[(text, aa, lead, f)]
            s = Settings(size=size, antialias=aa, lead_in_ms=lead, lead_out_ms=lead, face=f)
            held = held_frames(text, s, faces[f])
            print(f"{f:<8} {text:<8} {aa:<6} {lead:7.0f} {n:6d} {held:5d} {wall:7.2f} "
                  f"{n / wall:6.1f} {1000 * cpu / n:12.1f}")  # fmt: skip


if __name__ == "__main__":
    main()
