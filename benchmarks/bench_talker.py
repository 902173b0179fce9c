"""Building a talker: the first build (its targets read and mixed, its head cut, subdivided
and cached on disk) and a later one in a fresh process (the head read from the disk cache).

Run from the repository root:  python benchmarks/bench_talker.py [--talkers amara,leo]

Each build runs in its own process with its own, empty or warm, ``LIPSTIM_CACHE``; prints
seconds per build, the human head's beside them, and the machine.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from machine import describe  # noqa: E402  (benchmarks/machine.py)

CODE = "from stimuli.face.loader import load_face; load_face({!r})"


def build(face: str, cache: str) -> float:
    env = {**os.environ, "LIPSTIM_CACHE": cache}
    start = time.perf_counter()
    subprocess.run([sys.executable, "-c", CODE.format(face)], check=True, env=env)
    return time.perf_counter() - start


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--talkers", default="human,amara,leo")
    args = ap.parse_args()
    print(f"machine: {describe()}")
    print("face       first build (empty cache)   again (warm cache)   (s, incl. start-up)")
    for face in args.talkers.split(","):
        with tempfile.TemporaryDirectory() as cache:
            first, again = build(face, cache), build(face, cache)
        print(f"{face:<10} {first:8.2f}                    {again:8.2f}")


if __name__ == "__main__":
    main()
