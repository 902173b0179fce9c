"""Shared fixtures: running the real ``lipstim`` command, probing real video files."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def run_lipstim(*args, env=None, timeout=300) -> subprocess.CompletedProcess:
    """Run ``python -m stimuli ARGS`` in a fresh process (its own OpenGL platform)."""
    full_env = {k: v for k, v in os.environ.items() if k not in ("PYOPENGL_PLATFORM",)}
    full_env.update(env or {})
    return subprocess.run(
        [sys.executable, "-m", "stimuli", *map(str, args)],
        capture_output=True,
        text=True,
        env=full_env,
        timeout=timeout,
        cwd=ROOT,
    )


def run_python(code: str, env=None, timeout=300) -> subprocess.CompletedProcess:
    """Run a Python snippet in a fresh process."""
    full_env = {k: v for k, v in os.environ.items() if k not in ("PYOPENGL_PLATFORM", "LIPSTIM_GL")}
    full_env.update(env or {})
    return subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env=full_env,
        timeout=timeout,
        cwd=ROOT,
    )


def probe(path) -> dict:
    """What the file really holds (PyAV on libavformat), not what the writer claims."""
    import av

    with av.open(str(path)) as c:
        s = c.streams.video[0]
        cc = s.codec_context
        frames = sum(1 for _ in c.decode(video=0))
        return {
            "codec": cc.name,
            "pix_fmt": cc.pix_fmt,
            "r_frame_rate": s.base_rate,
            "avg_frame_rate": s.average_rate,
            "width": cc.width,
            "height": cc.height,
            "decoded_frames": frames,
            "nb_frames": s.frames,
            "color_primaries": cc.color_primaries,
            "color_trc": cc.color_trc,
            "colorspace": cc.colorspace,
            "duration_s": float(s.duration * s.time_base) if s.duration else None,
        }


def decode_luma(path) -> list:
    """Each frame's Y' plane as a (H, W) uint8 array."""
    import av
    import numpy as np

    out = []
    with av.open(str(path)) as c:
        for frame in c.decode(video=0):
            plane = frame.planes[0]
            buf = np.frombuffer(bytes(plane), dtype=np.uint8).reshape(plane.height, plane.line_size)
            out.append(buf[:, : plane.width].copy())
    return out


@pytest.fixture(scope="session")
def face():
    from stimuli.face.face import load_face

    return load_face()
