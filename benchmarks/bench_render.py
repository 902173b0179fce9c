"""Render pipeline benchmark: lipstim's renderer beside a floor and a naive pyrender loop, on
the same mesh, the same camera and the same machine, in one run.

    .venv/bin/python benchmarks/bench_render.py [--frames 60] [--rounds 3]
        [--sizes 640x480,1280x720] [--gl egl|osmesa] [--face NAME|FACE.toml]

Rows (per size):

* ``lipstim msaa4`` / ``lipstim ssaa2``: the product path for video (Blinn-Phong, linear-light
  resolve, BT.709 encode and luminance on the GPU, RGB8 readback), with the default level of
  detail (``reduced``: fewer triangles drawn where the skin is flat, :mod:`stimuli.render.detail`);
  ``lipstim msaa4 full`` draws every triangle;
* ``floor msaa4``: the least a renderer of this mesh can do per frame (a Lambert program, one
  buffer update, blit resolve, RGB8 readback; :class:`stimuli.render.baselines.FloorRenderer`),
  on every triangle; ``floor msaa4 reduced`` on the triangles lipstim's reduced level draws;
* ``naive msaa4``: pyrender used directly (a new Mesh every frame, PBR shader, colour and depth
  readback; :class:`stimuli.render.baselines.NaiveRenderer`).

Columns, median ms per frame over each round, best round of ``--rounds`` (rounds interleave
the rows, so background load hits them alike): ``pose`` (muscle model and jaw), ``normals``
(vertex normals and buffer upload; the naive loop's mesh rebuild is in its render column),
``render`` (draw, resolve, encode pass, readback), ``encode`` (ffmpeg libx264 alone), then
``e2e`` -- the whole loop as ``lipstim say`` runs it, frames piped to ffmpeg by the writer
thread, ending when the file is complete -- in ms per frame and frames per second, and the CPU
time per frame of this process plus ffmpeg.  Nothing is asserted: speed is measured here.
"""

from __future__ import annotations

import argparse
import math
import resource
import statistics
import tempfile
import time
from fractions import Fraction
from pathlib import Path

from machine import describe as machine  # benchmarks/machine.py


def cpu_seconds() -> float:
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--sizes", default="640x480,1280x720")
    ap.add_argument("--gl", default=None)
    ap.add_argument("--face", default="human", help="a built-in face or a face TOML")
    ap.add_argument(
        "--rows",
        default="lipstim-msaa4,lipstim-msaa4-full,lipstim-ssaa2,floor-msaa4,floor-msaa4-reduced,"
        "naive-msaa4",
    )
    args = ap.parse_args()

    import numpy as np

    from stimuli.designs.pipeline.outputs import coded_output as output
    from stimuli.designs.pipeline.stimulus import reference_poses
    from stimuli.encode.ffmpeg import VideoWriter
    from stimuli.face.loader import load_face
    from stimuli.face.params import load_face_table
    from stimuli.render.baselines import FloorRenderer, NaiveRenderer
    from stimuli.render.renderer import FaceRenderer
    from stimuli.render.scene import frame_camera, load_lighting, load_view
    from stimuli.render.vertices import normal_topology, vertex_block

    face = load_face(args.face)
    table = dict(load_face_table(args.face).data)
    values = [
        {"jaw_deg": 14.0 * (0.5 - 0.5 * math.cos(i / 9)), "orbicularis_oris": 0.3 * (i % 7) / 6}
        for i in range(args.frames)
    ]
    names = list(face.parts)
    n_verts = sum(len(p.vertices) for p in face.parts.values())
    n_tris = sum(len(p.faces) for p in face.parts.values())
    all_faces = np.vstack(
        [
            face.parts[n].faces + sum(len(face.parts[m].vertices) for m in names[:i])
            for i, n in enumerate(names)
        ]  # fmt: skip
    )
    corners, op = normal_topology(all_faces, n_verts, all_faces)  # every face is drawn
    rows = args.rows.split(",")
    if "floor-msaa4-reduced" in rows and not any(r.count("-") == 1 and r.startswith("lipstim")
                                                for r in rows):  # fmt: skip
        raise SystemExit("floor-msaa4-reduced draws a lipstim row's reduced triangles: "
                         "add lipstim-msaa4 or lipstim-ssaa2 to --rows")  # fmt: skip
    refs = reference_poses(face)
    starts = np.cumsum([0] + [len(face.parts[n].vertices) for n in names])
    ms = lambda xs: 1000 * statistics.median(xs)  # noqa: E731

    print(f"machine   {machine()}")
    print(f"mesh      face {face.name}: {n_verts} vertices, {n_tris} triangles in {len(names)} parts; "
          f"{args.frames} frames, best of {args.rounds} rounds")  # fmt: skip
    for size_text in args.sizes.split(","):
        width, height = (int(v) for v in size_text.split("x"))
        size = (width, height)
        video = [output("video", "bt709", "uint8")]
        made = {}
        drawn = {}
        for row in rows:
            kind, aa, *level = row.split("-")
            if kind == "lipstim":
                made[row] = FaceRenderer(face.parts, size=size, backend=args.gl, antialias=aa,
                                         outputs=video, landmarks=face.landmarks,
                                         face_table=table, detail=(level or ["reduced"])[0],
                                         reference_poses=refs)  # fmt: skip
                drawn[row] = sum(len(f) for f in made[row]._drawn.values())
                if not level:  # the reduced triangles, for the floor's second row
                    reduced = np.vstack([made[row]._drawn[n] + starts[i] for i, n in
                                         enumerate(names)])  # fmt: skip
        camera = frame_camera(load_view("front"), face.parts, face.landmarks, width / height)
        if "floor-msaa4" in rows:
            made["floor-msaa4"] = FloorRenderer(all_faces, n_verts, camera, size, args.gl)
            drawn["floor-msaa4"] = len(all_faces)
        if "floor-msaa4-reduced" in rows:
            made["floor-msaa4-reduced"] = FloorRenderer(reduced, n_verts, camera, size, args.gl)
            drawn["floor-msaa4-reduced"] = len(reduced)
        if "naive-msaa4" in rows:  # last: pyrender's teardown ends the EGL display
            made["naive-msaa4"] = NaiveRenderer(face.parts, camera, load_lighting(), size, args.gl)
            drawn["naive-msaa4"] = len(all_faces)
        backend = next(iter(made.values())).backend
        gl_name = next(r for r in made.values() if hasattr(r, "gl_renderer")).gl_renderer
        print(f"\n{width}x{height}   {backend}: {gl_name}")
        results = {row: [] for row in rows}
        for _ in range(args.rounds):
            for row in rows:
                r = made[row]
                t_pose, t_norm, t_render, frames = [], [], [], []
                for v in values:
                    t0 = time.perf_counter()
                    posed = face.pose(v)
                    t1 = time.perf_counter()
                    if row.startswith("lipstim"):
                        r.upload(posed)
                        t2 = time.perf_counter()
                        img = r.render_frame().images["video"]
                    elif row.startswith("floor"):
                        p = np.vstack([posed[n] for n in names]).astype(np.float32)
                        block = vertex_block(p, corners, op)
                        t2 = time.perf_counter()
                        img = r.render(block)
                    else:
                        t2 = time.perf_counter()
                        img = r.render(posed)
                    t3 = time.perf_counter()
                    t_pose.append(t1 - t0)
                    t_norm.append(t2 - t1)
                    t_render.append(t3 - t2)
                    frames.append(np.ascontiguousarray(img))
                with tempfile.TemporaryDirectory() as tmp:
                    t0 = time.perf_counter()
                    with VideoWriter(Path(tmp) / "b.mp4", size, Fraction(30)) as w:
                        for f in frames:
                            w.write(f)
                    t_encode = (time.perf_counter() - t0) / len(frames)
                    # End to end, as lipstim say runs it.
                    c0, t0 = cpu_seconds(), time.perf_counter()
                    with VideoWriter(Path(tmp) / "e.mp4", size, Fraction(30)) as w:
                        if row.startswith("lipstim"):  # pipelined, as render_stimulus does
                            for f in r.render_sequence(face.pose(v) for v in values):
                                w.write(f.images["video"])
                        for v in values if not row.startswith("lipstim") else ():
                            posed = face.pose(v)
                            if row.startswith("floor"):
                                p = np.vstack([posed[n] for n in names]).astype(np.float32)
                                block = vertex_block(p, corners, op)
                                img = r.render(block)  # bottom row first: the floor skips the flip
                            else:
                                img = np.ascontiguousarray(r.render(posed))
                            w.write(img)
                    e2e = (time.perf_counter() - t0) / len(values)
                    cpu = (cpu_seconds() - c0) / len(values)
                results[row].append(
                    (ms(t_pose), ms(t_norm), ms(t_render), 1000 * t_encode, 1000 * e2e, 1000 * cpu)
                )
        print(f"{'row':<20} {'tris':>6} {'pose':>6} {'normals':>8} {'render':>7} {'encode':>7} "
              f"{'e2e ms':>7} {'e2e fps':>8} {'cpu ms':>7}")  # fmt: skip
        best = {}
        for row in rows:
            b = min(results[row], key=lambda x: x[4])
            best[row] = b
            print(f"{row:<20} {drawn[row]:6d} {b[0]:6.2f} {b[1]:8.2f} {b[2]:7.2f} {b[3]:7.2f} "
                  f"{b[4]:7.2f} {1000 / b[4]:8.1f} {b[5]:7.2f}")  # fmt: skip
        for lip, floor in (("lipstim-msaa4", "floor-msaa4"), ("lipstim-msaa4", "floor-msaa4-reduced"),
                           ("lipstim-msaa4-full", "floor-msaa4")):  # fmt: skip
            if floor in best and lip in best:
                f, m = best[floor], best[lip]
                print(f"{lip} / {floor}: render {m[2] / f[2]:.2f}x, normals+render "
                      f"{(m[1] + m[2]) / (f[1] + f[2]):.2f}x, e2e {m[4] / f[4]:.2f}x")  # fmt: skip
        if "naive-msaa4" in best and "lipstim-msaa4" in best:
            n, m = best["naive-msaa4"], best["lipstim-msaa4"]
            print(f"naive / lipstim msaa4: normals+render {(n[1] + n[2]) / (m[1] + m[2]):.1f}x, "
                  f"e2e {n[4] / m[4]:.1f}x")  # fmt: skip
        for row in rows:
            if not row.startswith("naive"):
                made[row].close()
        if "naive-msaa4" in made:
            made["naive-msaa4"].close()


if __name__ == "__main__":
    main()
