"""Exact frame times.  Frame n of a stimulus is shown at t = n / fps, with fps a fraction."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np

from visemes.errors import LipstimError

DEFAULT_FPS = "30"  # the frame rate of every command and stimulus unless one is given
COMMON_RATES = ("24", "25", "30000/1001", "30", "50", "60000/1001", "60")


def parse_fps(value: str | int | float | Fraction) -> Fraction:
    """Parse a frame rate: ``"30"``, ``"30000/1001"``, ``29.97`` (-> 30000/1001), 25, ...

    Decimal NTSC spellings (23.976, 29.97, 59.94) map to their exact /1001 fractions.
    Raises LipstimError for a non-positive or unparsable rate.
    """
    if isinstance(value, Fraction):
        fps = value
    else:
        text = str(value).strip()
        ntsc = {
            "23.976": Fraction(24000, 1001),
            "29.97": Fraction(30000, 1001),
            "59.94": Fraction(60000, 1001),
        }
        try:
            fps = ntsc[text] if text in ntsc else Fraction(text)
        except (ValueError, ZeroDivisionError):
            raise LipstimError(
                f"frame rate '{value}' is not a number or fraction; use e.g. "
                f"{', '.join(COMMON_RATES)}"
            ) from None
    if not 1 <= fps <= 1000:
        raise LipstimError(f"frame rate {fps} is outside 1..1000 frames per second")
    return fps


def fps_string(fps: Fraction) -> str:
    """``"30/1"``, ``"30000/1001"``: the form ffmpeg and the sidecar use."""
    return f"{fps.numerator}/{fps.denominator}"


def frame_count(duration: float, fps: Fraction) -> int:
    """Frames needed to cover ``duration`` seconds: ceil(duration * fps), at least 1.

    The duration is taken to the microsecond, so 1.0 s at 30 fps is exactly 30 frames.
    """
    exact = Fraction(round(duration * 1_000_000), 1_000_000) * fps
    return max(1, math.ceil(exact))


def frame_times(n_frames: int, fps: Fraction) -> np.ndarray:
    """``(n_frames,)`` float64 seconds, element n = n / fps (correctly rounded)."""
    return np.array([float(Fraction(n) / fps) for n in range(n_frames)], dtype=np.float64)
