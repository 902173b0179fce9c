"""Shared fixtures: running the real ``lipstim`` command, probing real video files."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def pytest_configure(config):
    """One disk cache (level-of-detail reductions, colour tables) for the whole run, inherited
    by every subprocess and outside the user's own: each run computes them afresh and leaves
    ~/.cache alone."""
    if "LIPSTIM_CACHE" not in os.environ:
        import tempfile

        os.environ["LIPSTIM_CACHE"] = config._lipstim_cache = tempfile.mkdtemp(
            prefix="lipstim-test-cache-"
        )


def pytest_unconfigure(config):
    made = getattr(config, "_lipstim_cache", None)
    if made:
        import shutil

        shutil.rmtree(made, ignore_errors=True)
        os.environ.pop("LIPSTIM_CACHE", None)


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


FRESH_PROCESS_OPTIONS = ("--gl", "--workers", "--dask", "--scheduler")


def lipstim(*args, env=None) -> subprocess.CompletedProcess:
    """Run ``lipstim ARGS`` in this process: the real parser and handlers, with stdout and
    stderr captured and the exit status as ``returncode`` (an argparse exit's too).  The face
    cache and the OpenGL platform are shared with the rest of the run, which makes it several
    seconds quicker than :func:`run_lipstim`.  A command that picks its OpenGL platform
    (``--gl``, ``LIPSTIM_GL``) or starts worker processes (``--workers``, ``--dask``) runs in
    a fresh process instead, through :func:`run_lipstim`."""
    import contextlib
    import io

    from stimuli.cli.main import main

    argv = [str(a) for a in args]
    env = dict(env or {})
    fresh = any(a.split("=")[0] in FRESH_PROCESS_OPTIONS for a in argv)
    if fresh or {"LIPSTIM_GL", "PYOPENGL_PLATFORM"} & set(env):
        return run_lipstim(*argv, env=env)
    saved = {k: os.environ.get(k) for k in env}
    out, err = io.StringIO(), io.StringIO()
    try:
        os.environ.update(env)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(argv)
            except SystemExit as exc:  # argparse: --help, usage errors
                code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return subprocess.CompletedProcess(["lipstim", *argv], code, out.getvalue(), err.getvalue())


def assert_one_line_error(proc, *needles) -> None:
    """``proc`` (a :func:`lipstim` or :func:`run_lipstim` result) failed with exit status 1
    and one ``lipstim: error:`` line holding every needle, and no traceback."""
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("lipstim: error: "), proc.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]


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
    """The default face (the MakeHuman talker)."""
    from stimuli.face.loader import load_face

    return load_face()


@pytest.fixture(scope="session")
def generated_face():
    """The generated face ``default`` (for tests of the parametric generator itself)."""
    from stimuli.face.loader import load_face

    return load_face("default")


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


def closure_and_burst_ms(y, rate=48000):
    """The tests' own stop detector, independent of lipstim's: the energy of the first
    difference in 1 ms frames; the closure is the longest run of frames more than 25 dB under
    the loudest frame, inside the speech (from the first to the last frame within 40 dB of
    the loudest).  Returns (first closure frame, first frame after it) in ms."""
    import numpy as np

    hop = rate // 1000
    d = np.diff(np.asarray(y, float), prepend=float(y[0]))
    n = len(d) // hop
    e = 10 * np.log10(np.mean(d[: n * hop].reshape(n, hop) ** 2, axis=1) + 1e-6)
    speech = np.flatnonzero(e > e.max() - 40)
    quiet = e[speech[0] : speech[-1] + 1] < e.max() - 25
    runs, k = [], 0
    while k < len(quiet):
        if quiet[k]:
            j = k
            while j < len(quiet) and quiet[j]:
                j += 1
            runs.append((k, j))
            k = j
        else:
            k += 1
    a, b = max(runs, key=lambda r: r[1] - r[0])
    return speech[0] + a, speech[0] + b


def write_praat_textgrid(path, segments, end):
    """A TextGrid of ``segments`` written by praatio itself (as an aligner's would be), not
    by lipstim's writer; silences as empty intervals."""
    from praatio import textgrid

    tg = textgrid.Textgrid()
    entries = [(round(s.start, 6), round(s.end, 6), "" if s.symbol == "sil" else s.label)
               for s in segments]  # fmt: skip
    tg.addTier(textgrid.IntervalTier("phones", entries, 0.0, end))
    tg.save(str(path), format="long_textgrid", includeBlankSpaces=True)
    return path
