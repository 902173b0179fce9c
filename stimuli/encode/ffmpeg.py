"""Video encoding, the one module that runs ffmpeg (the pinned binary of imageio-ffmpeg).

Frames are piped as raw RGB (already BT.709-encoded code values) into one ``ffmpeg``
process, which writes every requested file from that one stream:

* **MP4**: H.264 (libx264), yuv420p, constant frame rate, ``+faststart``; audio AAC (or
  FLAC) when there is audio.  Rate control is constant quality (``crf``) with x264's
  macroblock tree off (``mbtree=0``, :data:`X264_PARAMS`): the tree moves bits from what
  changes to what stays, which in a talking face is from the mouth to the rest of the face
  (measured on the default face at crf 18: 44.0 dB PSNR in the moving pixels with it,
  48.4 dB without, against 57 dB in the still ones).  The default preset,
  ``veryfast`` (:data:`X264_PRESET`), then gives 47.7 dB there in half the encoding time of
  ``medium``; the files are about twice the size (a few hundred kbit/s at 640x480), which
  does not matter for stimuli (docs/benchmarks.md);
* **WebM** (optional): VP9 (libvpx-vp9, constant quality), yuv420p; audio Opus.

Both use the BT.709 R'G'B' -> Y'CbCr matrix in limited range, with the stream tagged bt709
(``color_space``, ``color_primaries``, ``color_transfer``); without the explicit matrix ffmpeg
would use BT.601.  The 4:2:0 chroma is sited "left" (:data:`CHROMA_LOCATION`), where H.264
decoders and players put it.  Settings that affect the bytes are fixed (thread counts,
bitexact muxing), so the same frames give the same files.  Audio comes in as a WAV already
placed on the video's timeline (:mod:`stimuli.encode.audio`), so ffmpeg only encodes and
muxes it; or, for a re-encoded copy of a video (degradations), the input's audio stream is
copied unchanged (``audio_copy``).

ffmpeg runs in its own process and a writer thread feeds its pipe
(:class:`~stimuli.encode.background.Background`), so the render loop never waits on the
pipe and encoding overlaps rendering on the second core.

Each file is written under a temporary name in its folder and renamed into place only when
ffmpeg has succeeded: a killed or failed run never leaves a finished-looking file.
"""

from __future__ import annotations

import os
import subprocess
from dataclasses import dataclass
from fractions import Fraction
from functools import lru_cache
from pathlib import Path

import numpy as np

from stimuli.encode.audio import write_temp_wav
from stimuli.encode.background import Background
from visemes.errors import LipstimError

X264_PRESET = "veryfast"  # the default x264 preset (see the module docstring)
X264_PARAMS = "mbtree=0"  # always: uniform quality over time, the mouth not starved
AUDIO_CODECS = {"aac": ("aac", ["-b:a", "192k"]), "flac": ("flac", [])}
COPY = "copy"  # the audio stream of another file, muxed as it is (not re-encoded)
# Chroma is filtered from full-resolution Cb/Cr (``full_chroma_inp``) and sited "left", the
# H.264 / MPEG-2 4:2:0 default that decoders assume when a stream says nothing: each chroma
# sample co-sited with the even luma column, vertically halfway between its two rows.
# Without these swscale averages each 2x2 block (sited at its centre), half a luma pixel
# to the right of where every decoder puts it.
CHROMA_LOCATION = "left"
COLOUR_FILTER = (
    "scale=out_color_matrix=bt709:out_range=tv:"
    "flags=bicubic+accurate_rnd+full_chroma_int+full_chroma_inp:"
    f"out_chroma_loc={CHROMA_LOCATION},"
    "format=yuv420p,"
    "setparams=range=tv:color_primaries=bt709:color_trc=bt709:colorspace=bt709"
)
COLOUR_TAGS = [
    "-colorspace", "bt709", "-color_primaries", "bt709", "-color_trc", "bt709",
    "-color_range", "tv", "-chroma_sample_location", CHROMA_LOCATION,
]  # fmt: skip
BITEXACT = ["-map_metadata", "-1", "-fflags", "+bitexact", "-flags:v", "+bitexact",
            "-flags:a", "+bitexact"]  # fmt: skip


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


@dataclass(frozen=True)
class Target:
    """One file ffmpeg writes: ``codec`` ``h264`` (MP4) or ``vp9`` (WebM), at quality
    ``crf`` (x264 0..51, VP9 0..63), x264 ``preset``."""

    path: Path
    codec: str = "h264"
    crf: int = 18
    preset: str = X264_PRESET

    def describe(self) -> dict:
        if self.codec == "h264":
            return {
                "codec": "h264 (libx264)",
                "container": "mp4",
                "crf": self.crf,
                "preset": self.preset,
                "x264_params": X264_PARAMS,
                "pix_fmt": "yuv420p",
                "matrix": "bt709",
                "range": "tv",
                "chroma_location": CHROMA_LOCATION,
                "frame_rate_mode": "cfr",
                "faststart": True,
            }
        return {
            "codec": "vp9 (libvpx-vp9)",
            "container": "webm",
            "crf": self.crf,
            "deadline": "good",
            "cpu_used": 4,
            "pix_fmt": "yuv420p",
            "matrix": "bt709",
            "range": "tv",
            "chroma_location": CHROMA_LOCATION,
            "timestamps": "1 ms (Matroska)",
        }


def input_args(width: int, height: int, fps: Fraction, audio_wav: Path | None) -> list[str]:
    """ffmpeg's global and input options: raw RGB24 frames on stdin, then the audio (a WAV,
    or the file whose audio stream is copied)."""
    rate = f"{fps.numerator}/{fps.denominator}"
    args = [ffmpeg_exe(), "-hide_banner", "-loglevel", "error", "-nostdin", "-y",
            "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{width}x{height}",
            "-framerate", rate, "-i", "pipe:0"]  # fmt: skip
    if audio_wav is not None:
        args += ["-i", str(audio_wav)]
    return args


def output_args(target: Target, fps: Fraction, audio_codec: str | None) -> list[str]:
    """The options for one output file (without its path)."""
    rate = f"{fps.numerator}/{fps.denominator}"
    args = ["-map", "0:v:0"] + (["-map", "1:a:0"] if audio_codec else [])
    args += ["-vf", COLOUR_FILTER]
    if target.codec == "h264":
        args += ["-c:v", "libx264", "-preset", target.preset, "-crf", str(target.crf),
                 "-x264-params", X264_PARAMS, "-threads", "2"]  # fmt: skip
    else:
        args += ["-c:v", "libvpx-vp9", "-crf", str(target.crf), "-b:v", "0",
                 "-deadline", "good", "-cpu-used", "4", "-row-mt", "0", "-threads", "2",
                 "-tile-columns", "0"]  # fmt: skip
    args += ["-pix_fmt", "yuv420p", *COLOUR_TAGS, "-fps_mode", "cfr", "-r", rate]
    if audio_codec == COPY:
        args += ["-c:a", "copy"]
    elif audio_codec:
        if target.codec == "h264":
            name, extra = AUDIO_CODECS[audio_codec]
            args += ["-c:a", name, *extra]
        else:
            args += ["-c:a", "libopus", "-b:a", "128k"]
        args += ["-ac", "1"]
    if target.codec == "h264":
        args += ["-movflags", "+faststart"]
    args += [*BITEXACT, "-f", "mp4" if target.codec == "h264" else "webm"]
    return args


class VideoWriter:
    """Write frames to an H.264 MP4 (and optionally a WebM beside it), atomically.

    Parameters
    ----------
    path : the MP4 (``.mp4``).
    size : (width, height), even.
    fps : exact frame rate.
    crf : x264 constant rate factor, 0..51 (18 is visually lossless).
    preset : x264 preset (:data:`X264_PRESET`, ``veryfast``).
    webm : also write this ``.webm`` (VP9 at ``webm_crf``, 0..63; Opus audio).
    audio : ``(int16 samples, rate)`` already placed on the video's timeline, or None.
    audio_codec : ``aac`` (default) or ``flac`` for the MP4.
    audio_copy : an MP4 whose first audio stream goes into the MP4 as it is (stream copy:
        the same packets and timestamps, e.g. for a degraded copy of a stimulus); instead of
        ``audio``.
    queue_depth : frames that may wait for the pipe.

    Use as a context manager; :meth:`write` takes ``(height, width, 3)`` uint8 frames, which
    must not be modified afterwards (they are written from another thread).
    """

    def __init__(
        self,
        path,
        size,
        fps: Fraction,
        crf: int = 18,
        preset: str = X264_PRESET,
        webm=None,
        webm_crf: int = 31,
        audio: tuple[np.ndarray, int] | None = None,
        audio_codec: str = "aac",
        audio_copy: str | Path | None = None,
        queue_depth: int = 4,
    ):
        self.path = Path(path)
        self.width, self.height = size
        if self.width % 2 or self.height % 2:
            raise LipstimError(f"video size {self.width}x{self.height} must be even for yuv420p")
        if not 0 <= crf <= 51:
            raise LipstimError(f"crf {crf} is outside 0..51 (H.264)")
        if webm is not None and not 0 <= webm_crf <= 63:
            raise LipstimError(f"webm crf {webm_crf} is outside 0..63 (VP9)")
        if audio_codec not in AUDIO_CODECS:
            raise LipstimError(
                f"unknown audio codec '{audio_codec}'; valid: {', '.join(AUDIO_CODECS)}"
            )
        self.fps = Fraction(fps)
        self.frames = 0
        self.targets = [Target(self.path, "h264", crf, preset)]
        if webm is not None:
            self.targets.append(Target(Path(webm), "vp9", webm_crf))
        self._tmp = {t.path: t.path.with_name(f".{t.path.name}.partial-{os.getpid()}")
                     for t in self.targets}  # fmt: skip
        self._wav = None
        if audio_copy is not None and (audio is not None or webm is not None):
            raise LipstimError("audio_copy goes alone into an MP4 (no audio samples, no WebM)")
        if audio is not None:
            samples, rate = audio
            self._wav = write_temp_wav(self.path, samples, rate)
        second = Path(audio_copy) if audio_copy is not None else self._wav
        codec = COPY if audio_copy is not None else audio_codec if audio is not None else None
        args = input_args(self.width, self.height, self.fps, second)
        for t in self.targets:
            args += [*output_args(t, self.fps, codec), str(self._tmp[t.path])]
        self.command = args
        try:
            self._proc = subprocess.Popen(args, stdin=subprocess.PIPE, stderr=subprocess.PIPE)
        except OSError:
            self._cleanup()
            raise
        self._pipe = Background(self._send, depth=queue_depth, name="lipstim-ffmpeg")

    def _send(self, frame: np.ndarray) -> None:
        self._proc.stdin.write(memoryview(frame).cast("B"))

    def write(self, frame: np.ndarray) -> None:
        if frame.shape != (self.height, self.width, 3) or frame.dtype != np.uint8:
            raise ValueError(f"frame must be ({self.height}, {self.width}, 3) uint8")
        try:
            self._pipe.put(np.ascontiguousarray(frame))
        except (BrokenPipeError, OSError):
            self._fail()
        self.frames += 1

    def _stderr(self) -> str:
        err = self._proc.stderr.read().decode(errors="replace").strip() if self._proc.stderr else ""
        return err.splitlines()[-1] if err else f"exit status {self._proc.returncode}"

    def _fail(self):
        self._pipe.abandon()
        if self._proc.poll() is None:
            self._proc.kill()
        self._proc.wait()
        last = self._stderr()
        self._cleanup()
        raise LipstimError(f"ffmpeg failed writing {self.path}: {last}")

    def close(self) -> list[Path]:
        """Finish the files and move them into place; returns their paths."""
        try:
            self._pipe.close()
        except (BrokenPipeError, OSError):
            self._fail()
        self._proc.stdin.close()
        if self._proc.wait() != 0:
            last = self._stderr()
            self._cleanup()
            raise LipstimError(f"ffmpeg failed writing {self.path}: {last}")
        self._proc.stderr.close()
        for final, tmp in self._tmp.items():
            os.replace(tmp, final)
        self._cleanup()
        return [t.path for t in self.targets]

    def _cleanup(self) -> None:
        for tmp in self._tmp.values():
            tmp.unlink(missing_ok=True)
        if self._wav is not None:
            self._wav.unlink(missing_ok=True)

    def abort(self) -> None:
        """Stop ffmpeg and remove the partial files."""
        if self._proc.poll() is None:
            self._proc.kill()
        self._pipe.abandon()
        self._proc.wait()
        for stream in (self._proc.stdin, self._proc.stderr):
            try:
                stream.close()
            except (BrokenPipeError, OSError):
                pass
        self._cleanup()

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.close()
        else:
            self.abort()
