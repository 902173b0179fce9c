"""Batch benchmark: an N-stimulus design rendered with 1 and 2 (or more) local workers.

    PYTHONPATH=. .venv/bin/python benchmarks/bench_batch.py [--n 100] [--size 64x48]
        [--antialias ssaa2|msaa4|none] [--workers 1,2] [--repeat 1] [--sample-every 10]
        [--keep DIR] [--json FILE]

Reports, for each worker count: wall time, stimuli and frames per second (the frames every
stimulus's sidecar counts, over the wall time), the speed-up over the first
worker count, each worker's peak RSS (psutil, sampled in the batch process after every
``--sample-every`` stimuli, and the worker's own ru_maxrss), and whether memory stays bounded
over the run (each worker's RSS at its last sample against its first sample after warm-up).
It also reports the CPU seconds the workers used and the load average before each run: on a
shared machine, "cores busy" below the worker count means other work took the cores.  With
``--repeat`` the worker counts alternate and the best run of each is compared.  Prints the
machine it ran on.  Nothing is asserted.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import tempfile
import time
from pathlib import Path

from machine import describe as machine  # benchmarks/machine.py


def design_text(n: int, size: tuple[int, int], antialias: str | None = None) -> str:
    """A design with N distinct VCV (then VCVCV) tokens as one text factor."""
    from stimuli.batch.params import _letters

    vowels, consonants = _letters(vowels=True), _letters(vowels=False)
    tokens = [f"{v}/{c}/{v}" for v in vowels for c in consonants]
    tokens += [f"{v}/{c}/{v}/{d}/{v}" for v in vowels for c in consonants for d in consonants]
    if n > len(tokens):
        raise SystemExit(f"--n at most {len(tokens)}")
    levels = ", ".join(f'"{t}"' for t in tokens[:n])
    return (
        f'[experiment]\nname = "bench-{n}"\n[factors]\ntext = [{levels}]\n'
        f"[settings]\nsize = [{size[0]}, {size[1]}]\n"
        + (f'antialias = "{antialias}"\n' if antialias else "")
    )


def run(design, out: Path, workers: int, every: int) -> dict:
    import psutil

    from stimuli.batch.run import run_batch

    samples: dict[int, list[tuple[int, float]]] = {}
    parent = psutil.Process()
    parent_rss = []
    done = [0]

    def on_result(outcome):
        done[0] += 1
        pid = (outcome.get("worker") or {}).get("pid")
        if pid is not None:
            samples.setdefault(pid, [])
        if done[0] % every == 0:
            parent_rss.append(parent.memory_info().rss / 2**20)
            for p in list(samples):
                try:
                    samples[p].append((done[0], psutil.Process(p).memory_info().rss / 2**20))
                except psutil.NoSuchProcess:
                    pass

    load_before = os.getloadavg()[0]
    cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    report = run_batch(design, out, workers=workers, force=True, quiet=True, on_result=on_result)
    wall = time.perf_counter() - t0
    cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime)
    sidecars = [json.loads(p.read_text()) for p in out.glob("*.json")]
    frames = sum(d["frame_count"] for d in sidecars if isinstance(d, dict) and "frame_count" in d)
    peaks: dict[int, float] = {}
    for o in report["stimuli"]:
        w = o.get("worker") or {}
        if "pid" in w:
            peaks[w["pid"]] = max(peaks.get(w["pid"], 0.0), w.get("peak_rss_mb", 0.0))
    return {
        "workers": workers,
        "wall_s": round(wall, 2),
        "stimuli": len(report["stimuli"]),
        "failed": report["counts"]["failed"],
        "stimuli_per_s": round(len(report["stimuli"]) / wall, 3),
        "frames": frames,
        "frames_per_s": round(frames / wall, 1),
        "worker_cpu_s": round(cpu, 1),  # workers and their ffmpeg, user + system
        "cores_used": round(cpu / wall, 2),
        "load_before": round(load_before, 2),
        "worker_peak_rss_mb": {str(k): round(v, 1) for k, v in peaks.items()},
        "worker_rss_samples_mb": {
            str(k): [(n, round(r, 1)) for n, r in v] for k, v in samples.items()
        },
        "parent_rss_mb": [round(r, 1) for r in parent_rss],
    }


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--n", type=int, default=100, help="stimuli in the design (default 100)")
    ap.add_argument("--size", default="64x48", help="WIDTHxHEIGHT (default 64x48)")
    ap.add_argument("--antialias", default=None, help="ssaa2, msaa4 or none (default: ssaa2)")
    ap.add_argument("--workers", default="1,2", help="worker counts to compare (default 1,2)")
    ap.add_argument("--sample-every", type=int, default=10, help="RSS sample interval (stimuli)")
    ap.add_argument(
        "--repeat", type=int, default=1, help="runs per worker count, alternating (default 1)"
    )
    ap.add_argument("--keep", type=Path, help="keep the output folders under this folder")
    ap.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    args = ap.parse_args()
    size = tuple(int(v) for v in args.size.lower().split("x"))

    from stimuli.batch.design import load_design

    base = args.keep or Path(tempfile.mkdtemp(prefix="lipstim-bench-batch-"))
    base.mkdir(parents=True, exist_ok=True)
    path = base / "design.toml"
    path.write_text(design_text(args.n, size, args.antialias))
    design = load_design(path)
    print(f"machine: {machine()}")
    print(f"design: {args.n} stimuli (VCV tokens), {size[0]}x{size[1]}, 30 fps, "
          f"anti-aliasing {args.antialias or 'ssaa2 (default)'}")  # fmt: skip
    counts = [int(v) for v in args.workers.split(",")]
    runs: dict[int, list[dict]] = {w: [] for w in counts}
    for rep in range(args.repeat):
        for w in counts:  # alternating, so a busy spell on a shared machine hits both
            r = run(design, base / f"out-{w}", w, args.sample_every)
            runs[w].append(r)
            print(
                f"  run {rep + 1}, {w} worker(s): {r['wall_s']:.1f} s, "
                f"{r['stimuli_per_s']:.2f} stimuli/s, {r['frames_per_s']:.1f} frames/s, "
                f"{r['cores_used']:.2f} cores busy, "
                f"load average before {r['load_before']:.2f}, {r['failed']} failed"
            )
    best = {w: min(rs, key=lambda r: r["wall_s"]) for w, rs in runs.items()}
    base_wall = best[counts[0]]["wall_s"]
    print()
    print(
        "| workers | best wall s | median wall s | stimuli/s (best) | frames/s (best) "
        "| speed-up (best) | cores busy | peak RSS per worker, MiB | RSS drift per worker, MiB |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for w in counts:
        r = best[w]
        drift = []
        for series in r["worker_rss_samples_mb"].values():
            if len(series) >= 3:  # from the 2nd sample (after warm-up) to the last
                drift.append(f"{series[-1][1] - series[1][1]:+.1f}")
        r["speed_up"] = round(base_wall / r["wall_s"], 2)
        median = statistics.median(x["wall_s"] for x in runs[w])
        peaks = ", ".join(f"{v:.0f}" for v in r["worker_peak_rss_mb"].values())
        print(
            f"| {w} | {r['wall_s']:.1f} | {median:.1f} | {r['stimuli_per_s']:.2f} | "
            f"{r['frames_per_s']:.1f} | "
            f"{r['speed_up']:.2f}x | {r['cores_used']:.2f} | {peaks} | {', '.join(drift) or 'n/a'} |"
        )
    for w in counts:
        r = best[w]
        print(f"\nRSS samples, {w} worker(s), best run (after stimulus n: MiB):")
        for pid, series in r["worker_rss_samples_mb"].items():
            print(f"  worker {pid}: " + " ".join(f"{n}:{v:.0f}" for n, v in series))
        print("  batch process: " + " ".join(f"{v:.0f}" for v in r["parent_rss_mb"]))
    results = [r for w in counts for r in runs[w]]
    if args.json:
        args.json.write_text(json.dumps({"machine": machine(), "results": results}, indent=1))


if __name__ == "__main__":
    main()
