"""Track generation benchmark: ms of computation per second of speech, for every blending
method, on utterances of increasing length, with the machine named.

    .venv/bin/python benchmarks/bench_tracks.py [--fps 30] [--repeats 5]

A stimulus is a chain of VCV tokens (a/b/a/k/u/s/i ...), timed by the default duration
model.  The time covers the whole of ``make_tracks``: loading the tables, the context parser
and the blending.  Compare with rendering, about 140 ms per frame (4.2 s per second of speech
at 30 fps; docs/benchmarks.md).  Prints one table; nothing is asserted.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

from machine import describe as machine  # benchmarks/machine.py

CONSONANTS = ["b", "k", "s", "t", "m", "f", "d", "g", "sh", "l", "th", "v", "p", "n", "z"]
VOWELS = ["a", "i", "u", "e", "o"]


def utterance(n_tokens: int) -> str:
    """``n_tokens`` VCV syllables chained: a/b/i/k/u/..."""
    parts = [VOWELS[0]]
    for i in range(n_tokens):
        parts += [CONSONANTS[i % len(CONSONANTS)], VOWELS[(i + 1) % len(VOWELS)]]
    return "/".join(parts)


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--fps", default="30")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()

    import numpy

    from coarticulation.blending import make_tracks, methods
    from visemes.parse import segments_from_input

    print(f"machine: {machine()}; Python {platform.python_version()}, NumPy {numpy.__version__}")
    print(f"fps {args.fps}, median of {args.repeats} runs, whole make_tracks call")
    print()
    print(f"{'method':<20} {'tokens':>6} {'speech s':>9} {'frames':>7} {'ms':>8} {'ms / s':>8}")
    for name in methods():
        for n_tokens in (1, 10, 100, 1000):
            segs = segments_from_input(utterance(n_tokens))
            make_tracks(segs, fps=args.fps, method=name)  # warm caches (inventory, imports)
            runs = []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                tracks = make_tracks(segs, fps=args.fps, method=name)
                runs.append(time.perf_counter() - t0)
            ms = 1000 * statistics.median(runs)
            seconds = float(tracks.n_frames / tracks.fps)
            print(
                f"{name:<20} {n_tokens:>6} {seconds:>9.2f} {tracks.n_frames:>7} "
                f"{ms:>8.2f} {ms / seconds:>8.2f}"
            )
    render_ms_per_s = 140 * float(tracks.fps)
    print()
    print(f"rendering at ~140 ms per frame: ~{render_ms_per_s:.0f} ms per second of speech")


if __name__ == "__main__":
    main()
