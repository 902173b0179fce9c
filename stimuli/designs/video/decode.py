"""Reading stimulus videos back as RGB frames: the one designs module that uses PyAV.

The encoder (:mod:`stimuli.encode.ffmpeg`) writes Y'CbCr with the BT.709 matrix in limited
("tv") range.  Decoding here undoes exactly that, explicitly: swscale with the BT.709 matrix,
limited range in, full range out, bicubic chroma upsampling (swscale puts the chroma
where the encoder sites it, "left": a test checks a decoded one-pixel line stays centred)
with accurate rounding, and the bit-exact flag, so the same file always gives the same
pixels.  The result is ``(H, W, 3)`` uint8 R'G'B' in the file's transfer function (BT.709
OETF for lipstim videos; see :mod:`stimuli.designs.video.light` to get linear light).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import numpy as np

from visemes.errors import LipstimError


@dataclass(frozen=True)
class VideoInfo:
    """What a video file holds (from its container, not from a sidecar)."""

    width: int
    height: int
    fps: Fraction
    frame_count: int
    has_audio: bool


def _open(path):
    import av

    try:
        return av.open(str(path))
    except (av.error.FFmpegError, OSError) as exc:
        raise LipstimError(
            f"cannot read video {path}: {exc}; is it an .mp4 lipstim wrote?"
        ) from None


def video_info(path: str | Path) -> VideoInfo:
    """Size, exact frame rate, frame count (decoded, not the header's claim) and audio."""
    with _open(path) as c:
        if not c.streams.video:
            raise LipstimError(f"{path} has no video stream")
        s = c.streams.video[0]
        count = sum(1 for _ in c.decode(video=0))
        fps = Fraction(s.average_rate) if s.average_rate else Fraction(s.base_rate)
        return VideoInfo(
            s.codec_context.width, s.codec_context.height, fps, count, bool(c.streams.audio)
        )


def _to_rgb(frame) -> np.ndarray:
    from av.video.reformatter import ColorRange, Colorspace, Interpolation

    flags = (
        Interpolation.BICUBIC
        | Interpolation.ACCURATE_RND
        | Interpolation.FULL_CHR_H_INT
        | Interpolation.BITEXACT
    )
    rgb = frame.reformat(
        format="rgb24",
        src_colorspace=Colorspace.ITU709,
        dst_colorspace=Colorspace.ITU709,
        src_color_range=ColorRange.MPEG,
        dst_color_range=ColorRange.JPEG,
        interpolation=flags,
        threads=1,
    )
    return rgb.to_ndarray()


def iter_frames(path: str | Path) -> Iterator[np.ndarray]:
    """Every frame, in order, as ``(H, W, 3)`` uint8 R'G'B' (full range)."""
    with _open(path) as c:
        if not c.streams.video:
            raise LipstimError(f"{path} has no video stream")
        c.streams.video[0].thread_type = "SLICE"
        for frame in c.decode(video=0):
            yield _to_rgb(frame)


def frames_at(path: str | Path, indices) -> dict[int, np.ndarray]:
    """The frames with the given indices (0-based), decoding the file once."""
    wanted = set(int(i) for i in indices)
    out = {}
    count = 0
    frames = iter_frames(path)
    try:
        for n, frame in enumerate(frames):
            count = n + 1
            if n in wanted:
                out[n] = frame
                if len(out) == len(wanted):
                    break
    finally:
        frames.close()  # closes the container now, not when the generator is collected
    missing = sorted(wanted - set(out))
    if missing:
        raise LipstimError(f"{path} has no frame {missing[0]} (it has {count} frames)")
    return out
