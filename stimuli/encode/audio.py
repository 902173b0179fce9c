"""Audio placed sample-exactly against the video's frames.

A stimulus's audio arrives as ``(int16 mono samples, sample rate)``, with its t = 0 at the
start of the phoneme timeline (as espeak-ng or a recording gives it).  :func:`place_audio`
puts it on the video's timeline:

* resampled, if needed, to the output rate (48 kHz, what Opus requires and video expects),
  with a polyphase filter (deterministic);
* shifted so that its t = 0 falls at the first frame after the lead-in, plus the audio-video
  offset (``offset_ms`` > 0: audio later than the video; < 0: audio first);
* padded with silence or trimmed, at both ends, so it spans exactly ``frame_count / fps``
  seconds (rounded to the nearest sample).

Every number that went into the placement is returned for the sidecar.
"""

from __future__ import annotations

import math
import os
import wave
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import numpy as np

from visemes.errors import LipstimError

OUTPUT_RATE = 48000


@dataclass(frozen=True)
class Audio:
    """Mono int16 samples at ``rate`` Hz; sample 0 is at t = 0 of the phoneme timeline."""

    samples: np.ndarray
    rate: int

    def __post_init__(self):
        s = np.asarray(self.samples)
        if s.ndim != 1 or s.dtype != np.int16:
            raise LipstimError(
                f"audio must be mono int16 samples, got {s.dtype} with shape {s.shape} "
                "(convert with: ffmpeg -i IN -ac 1 -c:a pcm_s16le OUT.wav)"
            )
        if not 8000 <= int(self.rate) <= 192000:
            raise LipstimError(f"audio sample rate {self.rate} Hz is outside 8000..192000")

    @property
    def duration(self) -> float:
        return len(self.samples) / self.rate


def read_wav(path: str | Path) -> Audio:
    """A mono 16-bit PCM WAV file as :class:`Audio`."""
    path = Path(path)
    fix = f"convert it with: ffmpeg -i {path.name} -ac 1 -c:a pcm_s16le mono.wav"
    try:
        with wave.open(str(path), "rb") as w:
            channels, width, rate = w.getnchannels(), w.getsampwidth(), w.getframerate()
            raw = w.readframes(w.getnframes())
    except FileNotFoundError:
        raise LipstimError(f"{path}: no such audio file") from None
    except (wave.Error, EOFError) as exc:
        raise LipstimError(f"{path}: not a PCM WAV file ({exc}); {fix}") from None
    if channels != 1 or width != 2:
        raise LipstimError(
            f"{path}: {channels} channel(s) of {8 * width}-bit audio; lipstim takes mono 16-bit; "
            + fix
        )
    return Audio(np.frombuffer(raw, dtype="<i2").astype(np.int16), rate)


def write_wav(path: str | Path, samples: np.ndarray, rate: int) -> Path:
    """Write mono int16 ``samples`` as a PCM WAV file (plain; callers handle atomicity)."""
    import io

    path = Path(path)
    buf = io.BytesIO()  # built in memory: a failing disk is one OSError naming the file, with
    with wave.open(buf, "wb") as w:  # no half-closed Wave_write left to complain at exit
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(int(rate))
        w.writeframes(np.ascontiguousarray(samples, dtype="<i2").tobytes())
    try:
        path.write_bytes(buf.getvalue())
    except OSError as exc:  # no partial file; and a write error carries no file name
        path.unlink(missing_ok=True)
        raise OSError(exc.errno, exc.strerror, str(path)) from None
    return path


def resample(samples: np.ndarray, rate: int, out_rate: int) -> np.ndarray:
    """``samples`` at ``rate`` resampled to ``out_rate`` (polyphase, Kaiser window), int16.

    Sample k of the input lands at sample k * out_rate / rate of the output: the filter is
    linear-phase and centred, so timing is preserved."""
    if rate == out_rate:
        return np.asarray(samples, dtype=np.int16)
    from scipy.signal import resample_poly

    g = math.gcd(int(rate), int(out_rate))
    y = resample_poly(np.asarray(samples, dtype=np.float64), out_rate // g, rate // g)
    return np.clip(np.round(y), -32768, 32767).astype(np.int16)


def place_audio(
    audio: Audio,
    frame_count: int,
    fps: Fraction,
    offset_ms: float = 0.0,
    lead_in_frames: int = 0,
    out_rate: int = OUTPUT_RATE,
) -> tuple[np.ndarray, dict]:
    """The audio on the video's timeline: ``(int16 samples at out_rate, record)``.

    Sample 0 of ``audio`` goes to output sample ``round((lead_in_frames / fps + offset_ms /
    1000) * out_rate)`` (exact rational arithmetic; 1 ms is exactly 48 samples at 48 kHz).
    The result has ``round(frame_count * out_rate / fps)`` samples: silence where the audio
    does not reach, audio beyond either end cut off.
    """
    if not math.isfinite(offset_ms) or abs(offset_ms) > 10_000:
        raise LipstimError(f"audio offset {offset_ms} ms must be within +-10000 ms")
    fps = Fraction(fps)
    src = resample(audio.samples, audio.rate, out_rate)
    offset = Fraction(offset_ms).limit_denominator(10**6) / 1000
    start_exact = (Fraction(lead_in_frames) / fps + offset) * out_rate
    start = _round_half_up(start_exact)
    total = _round_half_up(Fraction(frame_count) * out_rate / fps)
    out = np.zeros(total, dtype=np.int16)
    lo, hi = max(start, 0), min(start + len(src), total)
    if hi > lo:
        out[lo:hi] = src[lo - start : hi - start]
    record = {
        "source_rate_hz": int(audio.rate),
        "source_samples": len(audio.samples),
        "rate_hz": int(out_rate),
        "resampled": audio.rate != out_rate,
        "samples": total,
        "audio_offset_ms": float(offset_ms),
        "audio_start_sample": int(start),
        "audio_start_exact_samples": str(start_exact),
        "trimmed_at_start_samples": int(max(0, -start)),
        "trimmed_at_end_samples": int(max(0, start + len(src) - total)),
        "silence_before_samples": int(max(0, min(start, total))),
        "silence_after_samples": int(max(0, total - max(start + len(src), 0))),
    }
    return out, record


def _round_half_up(x: Fraction) -> int:
    return math.floor(x + Fraction(1, 2))


def write_temp_wav(near: Path, samples: np.ndarray, rate: int) -> Path:
    """A hidden temporary WAV beside ``near`` (for ffmpeg's second input)."""
    tmp = near.with_name(f".{near.name}.audio-{os.getpid()}.wav")
    return write_wav(tmp, samples, rate)
