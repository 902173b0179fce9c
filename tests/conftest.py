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


def decode_audio(path, stream=0):
    """The first audio stream, decoded: ``(float64 mono samples, rate, codec name)``.

    Samples are scaled to int16 units whatever the decoder's sample format."""
    import av
    import numpy as np

    chunks = []
    with av.open(str(path)) as c:
        s = c.streams.audio[stream]
        rate, name = s.codec_context.sample_rate, s.codec_context.name
        for frame in c.decode(audio=stream):
            a = frame.to_ndarray()
            a = a[0] if a.ndim == 2 else a
            if a.dtype.kind == "f":
                a = a * 32768.0
            elif a.dtype == np.int32:
                a = a / 65536.0
            chunks.append(np.asarray(a, dtype=np.float64).reshape(-1))
    return np.concatenate(chunks), rate, name


def streams(path) -> dict:
    """Per-stream facts from the container: kind -> codec, duration (s), time base."""
    import av

    out = {}
    with av.open(str(path)) as c:
        for s in c.streams:
            d = float(s.duration * s.time_base) if s.duration else None
            out[s.type] = {"codec": s.codec_context.name, "duration_s": d, "time_base": s.time_base}
        out["container_duration_s"] = c.duration / 1e6 if c.duration else None
    return out


def locate(signal, template) -> int:
    """The lag (in samples) at which ``template`` best matches ``signal`` (cross-correlation)."""
    import numpy as np
    from scipy.signal import correlate

    c = correlate(
        np.asarray(signal, float), np.asarray(template, float), mode="valid", method="fft"
    )
    return int(np.argmax(c))
