"""Video encoding, the one module that runs ffmpeg (the pinned binary of imageio-ffmpeg).

Frames are piped as raw RGB into ``ffmpeg``, which runs as a separate process, so encoding
overlaps rendering on a second core.  The output is H.264 in MP4, yuv420p, constant frame
rate, the RGB->Y'CbCr matrix BT.709 with limited range, and the stream tagged bt709
(``color_space``, ``color_primaries``, ``color_transfer``).  Without the explicit matrix
ffmpeg would use BT.601.  Settings that affect the bytes are fixed (thread count, bitexact
muxing), so the same frames give the same file.

The file is written under a temporary name in the same folder and renamed into place only
when ffmpeg has succeeded: a killed or failed run never leaves a finished-looking file.
"""

from __future__ import annotations

import os
import subprocess
from fractions import Fraction
from functools import lru_cache
from pathlib import Path

import numpy as np

from visemes.errors import LipstimError


@lru_cache(maxsize=1)
def ffmpeg_exe() -> str:
    """Path of the pinned ffmpeg binary."""
    try:
        import imageio_ffmpeg
    except ImportError:
        raise LipstimError("imageio-ffmpeg is not installed; run ./run setup") from None
    return imageio_ffmpeg.get_ffmpeg_exe()


@lru_cache(maxsize=1)
def ffmpeg_version() -> str:
    """ffmpeg's version line, e.g. ``ffmpeg version n9.0.2 ...``."""
    out = subprocess.run([ffmpeg_exe(), "-version"], capture_output=True, text=True, check=True)
    return out.stdout.splitlines()[0]


def h264_args(width: int, height: int, fps: Fraction, crf: int, preset: str) -> list[str]:
    """The ffmpeg command line for raw RGB24 on stdin -> H.264 MP4 (BT.709, CFR)."""
    rate = f"{fps.numerator}/{fps.denominator}"
    return [
        ffmpeg_exe(),
        "-hide_banner",
        "-loglevel",
        "error",
        "-nostdin",
        "-y",
        "-f",
        "rawvideo",
        "-pix_fmt",
        "rgb24",
        "-s",
        f"{width}x{height}",
        "-framerate",
        rate,
        "-i",
        "pipe:0",
        "-vf",
        "scale=out_color_matrix=bt709:out_range=tv:flags=bicubic+accurate_rnd+full_chroma_int,"
        "format=yuv420p,"
        "setparams=range=tv:color_primaries=bt709:color_trc=bt709:colorspace=bt709",
        "-c:v",
        "libx264",
        "-preset",
        preset,
        "-crf",
        str(crf),
        "-threads",
        "2",
        "-pix_fmt",
        "yuv420p",
        "-colorspace",
        "bt709",
        "-color_primaries",
        "bt709",
        "-color_trc",
        "bt709",
        "-color_range",
        "tv",
        "-fps_mode",
        "cfr",
        "-r",
        rate,
        "-movflags",
        "+faststart",
        "-map_metadata",
        "-1",
        "-fflags",
        "+bitexact",
        "-flags:v",
        "+bitexact",
        "-f",
        "mp4",
    ]


class VideoWriter:
    """Write frames to an H.264 MP4, atomically.

    Parameters
    ----------
    path : the final file (``.mp4``).
    size : (width, height), even.
    fps : exact frame rate.
    crf : x264 constant rate factor, 0..51 (18 = visually lossless).
    preset : x264 preset (``medium``).

    Use as a context manager; :meth:`write` takes ``(height, width, 3)`` uint8 frames.
    """

    def __init__(self, path, size, fps: Fraction, crf: int = 18, preset: str = "medium"):
        self.path = Path(path)
        self.width, self.height = size
        if self.width % 2 or self.height % 2:
            raise LipstimError(f"video size {self.width}x{self.height} must be even for yuv420p")
        if not 0 <= crf <= 51:
            raise LipstimError(f"crf {crf} is outside 0..51")
        self.fps = fps
        self.frames = 0
        self._tmp = self.path.with_name(f".{self.path.name}.partial-{os.getpid()}")
        args = [*h264_args(self.width, self.height, fps, crf, preset), str(self._tmp)]
        self._proc = subprocess.Popen(args, stdin=subprocess.PIPE, stderr=subprocess.PIPE)

    def write(self, frame: np.ndarray) -> None:
        if frame.shape != (self.height, self.width, 3) or frame.dtype != np.uint8:
            raise ValueError(f"frame must be ({self.height}, {self.width}, 3) uint8")
        try:
            self._proc.stdin.write(np.ascontiguousarray(frame).tobytes())
        except BrokenPipeError:
            self._fail()
        self.frames += 1

    def _fail(self):
        err = self._proc.stderr.read().decode(errors="replace").strip() if self._proc.stderr else ""
        self.abort()
        raise LipstimError(
            f"ffmpeg failed writing {self.path}: {err.splitlines()[-1] if err else 'no message'}"
        )

    def close(self) -> Path:
        """Finish the file and move it into place; returns its path."""
        self._proc.stdin.close()
        err = self._proc.stderr.read().decode(errors="replace").strip()
        if self._proc.wait() != 0:
            self._tmp.unlink(missing_ok=True)
            last = err.splitlines()[-1] if err else f"exit status {self._proc.returncode}"
            raise LipstimError(f"ffmpeg failed writing {self.path}: {last}")
        os.replace(self._tmp, self.path)
        return self.path

    def abort(self) -> None:
        """Stop ffmpeg and remove the partial file."""
        if self._proc.poll() is None:
            self._proc.kill()
        self._proc.wait()
        self._tmp.unlink(missing_ok=True)

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.close()
        else:
            self.abort()
