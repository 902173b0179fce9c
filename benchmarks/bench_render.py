"""Render pipeline benchmark: ms per frame for pose (muscle model), render + readback, colour
encode, and H.264 encode, plus end-to-end frames per second, with the machine named.

    .venv/bin/python benchmarks/bench_render.py [--frames 60] [--size 640x480] [--gl egl|osmesa]
        [--antialias ssaa2|msaa4|none]

Prints one table; nothing is asserted (speed is measured here, not in tests).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import tempfile
import time
from fractions import Fraction
from pathlib import Path


def machine() -> str:
    cpu = platform.processor() or "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}"


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--size", default="640x480")
    ap.add_argument("--gl", default=None)
    ap.add_argument("--antialias", default="ssaa2")
    args = ap.parse_args()
    width, height = (int(v) for v in args.size.split("x"))

    from stimuli.encode.colour import encode_frame, transfer_lut
    from stimuli.encode.ffmpeg import VideoWriter
    from stimuli.face.face import load_face
    from stimuli.render.pyrender_adapter import FaceRenderer

    face = load_face()
    lut = transfer_lut("gamma-2.2", "bt709")
    poses = [
        {"jaw_deg": 14.0 * (0.5 - 0.5 * __import__("math").cos(i / 9)), "orbicularis_oris": 0.3}
        for i in range(args.frames)
    ]
    renderer = FaceRenderer(
        face.parts, size=(width, height), backend=args.gl, antialias=args.antialias
    )
    t_pose, t_render, t_colour = [], [], []
    frames = []
    t_all = time.perf_counter()
    for values in poses:
        t0 = time.perf_counter()
        posed = face.pose(values)
        t1 = time.perf_counter()
        img = renderer.render(posed)
        t2 = time.perf_counter()
        frames.append(encode_frame(img, lut))
        t3 = time.perf_counter()
        t_pose.append(t1 - t0)
        t_render.append(t2 - t1)
        t_colour.append(t3 - t2)
    loop = time.perf_counter() - t_all
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        with VideoWriter(Path(tmp) / "b.mp4", (width, height), Fraction(30)) as video:
            for f in frames:
                video.write(f)
        t_encode = (time.perf_counter() - t0) / len(frames)
    renderer.close()
    ms = lambda xs: 1000 * statistics.median(xs)  # noqa: E731
    n_verts = sum(len(p.vertices) for p in face.parts.values())
    print(f"machine     {machine()}")
    print(f"renderer    {renderer.backend}: {renderer.gl_renderer}; antialias {args.antialias}")
    print(f"mesh        {n_verts} vertices; {width}x{height}; {args.frames} frames")
    print(f"pose        {ms(t_pose):7.2f} ms/frame  (muscle model + jaw, all parts)")
    print(f"render      {ms(t_render):7.2f} ms/frame  (buffer update, draw, readback, downsample)")
    print(f"colour      {ms(t_colour):7.2f} ms/frame  (transfer LUT)")
    print(f"encode      {1000 * t_encode:7.2f} ms/frame  (ffmpeg libx264 medium, measured alone)")
    print(
        f"loop        {1000 * loop / args.frames:7.2f} ms/frame = {args.frames / loop:5.1f} fps "
        "(pose+render+colour, encode overlaps on the other core in lipstim say)"
    )


if __name__ == "__main__":
    main()
