"""Tracks: articulatory channels sampled at exact frame times, with CSV and JSON I/O.

The TextGrid export (phones and events tiers) is in :mod:`coarticulation.events`.
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path

import numpy as np

from coarticulation.timebase import fps_string, frame_times, parse_fps
from visemes.errors import LipstimError
from visemes.inputfiles import parse_guard, read_input
from visemes.segments import Segment

JSON_FORMAT = "lipstim-tracks/1"


@dataclass
class Tracks:
    """Per-frame values of named articulatory channels.

    Attributes
    ----------
    fps : Fraction
        Frame rate; frame n is at ``n / fps`` seconds.
    channels : tuple of str
        Channel names in column order (``jaw_deg`` in degrees, muscles as activations 0..1).
    values : ndarray, shape (n_frames, n_channels), float64
    segments : list of Segment
        The timed phonemes the tracks were made from.
    method : str
        The blending method that made them.
    params : dict
        Every parameter value the method used (recorded in the sidecar).
    """

    fps: Fraction
    channels: tuple[str, ...]
    values: np.ndarray
    segments: list[Segment] = field(default_factory=list)
    method: str = ""
    params: dict = field(default_factory=dict)

    def __post_init__(self):
        self.values = np.asarray(self.values, dtype=np.float64)
        if self.values.ndim != 2 or self.values.shape[1] != len(self.channels):
            raise ValueError(
                f"values must be (n_frames, {len(self.channels)}), got {self.values.shape}"
            )
        bad = ~np.isfinite(self.values)
        if bad.any():
            frame, col = np.argwhere(bad)[0]
            raise LipstimError(
                f"track '{self.channels[col]}' has a non-finite value at frame {frame}; "
                "every value must be a finite number"
            )

    @property
    def n_frames(self) -> int:
        return self.values.shape[0]

    @property
    def times(self) -> np.ndarray:
        """``(n_frames,)`` seconds, n / fps."""
        return frame_times(self.n_frames, self.fps)

    def channel(self, name: str) -> np.ndarray:
        """One channel's ``(n_frames,)`` values."""
        try:
            return self.values[:, self.channels.index(name)]
        except ValueError:
            raise LipstimError(
                f"no channel '{name}'; channels: {', '.join(self.channels)}"
            ) from None

    def frame(self, n: int) -> dict[str, float]:
        """Channel name -> value at frame n."""
        return dict(zip(self.channels, self.values[n].tolist(), strict=True))

    # --- CSV ------------------------------------------------------------------------------
    def to_csv(self) -> str:
        """CSV text: ``time`` (seconds) then one column per channel; floats in shortest
        round-trip form, so reading it back gives the same values bit for bit."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["time", *self.channels])
        for t, row in zip(self.times.tolist(), self.values.tolist(), strict=True):
            w.writerow([repr(t), *(repr(v) for v in row)])
        return buf.getvalue()

    @classmethod
    def from_csv(cls, path: str | Path, fps: str | Fraction | None = None) -> Tracks:
        """Read a tracks CSV.  The frame rate is inferred from the time column unless given.

        Raises LipstimError naming the file and line for a malformed file.
        """
        path = Path(path)
        try:
            text = read_input(path, "tracks").decode("utf-8")
        except UnicodeDecodeError:
            raise LipstimError(f"{path}: not UTF-8 text; save the file as UTF-8") from None
        rows = list(csv.reader(text.splitlines()))
        if not rows or rows[0][:1] != ["time"] or len(rows[0]) < 2:
            raise LipstimError(f"{path}, line 1: header must be 'time,<channel>,...'")
        header, body = rows[0], rows[1:]
        if not body:
            raise LipstimError(f"{path}: no frames after the header")
        data = np.empty((len(body), len(header)))
        for i, row in enumerate(body):
            if len(row) != len(header):
                raise LipstimError(
                    f"{path}, line {i + 2}: {len(row)} fields, header has {len(header)}"
                )
            for j, cell in enumerate(row):
                try:
                    data[i, j] = float(cell)
                except ValueError:
                    raise LipstimError(
                        f"{path}, line {i + 2}, column '{header[j]}': '{cell}' is not a number"
                    ) from None
                if not math.isfinite(data[i, j]):
                    raise LipstimError(
                        f"{path}, line {i + 2}, column '{header[j]}': value is {cell}; "
                        "tracks must be finite"
                    )
        if fps is None:
            if len(body) < 2:
                raise LipstimError(f"{path}: one frame only; give the frame rate explicitly")
            step = Fraction(data[1, 0] - data[0, 0]).limit_denominator(1001 * 1000)
            fps = 1 / step
        fps = parse_fps(fps)
        expected = frame_times(len(body), fps)
        off = np.abs(data[:, 0] - expected)
        if off.max() > 1e-6:
            line = int(off.argmax()) + 2
            raise LipstimError(
                f"{path}, line {line}: time {data[line - 2, 0]!r} is not frame "
                f"{line - 2} at {fps_string(fps)} fps"
            )
        return cls(fps=fps, channels=tuple(header[1:]), values=data[:, 1:], method="csv")

    # --- JSON -----------------------------------------------------------------------------
    def to_json(self) -> str:
        """JSON text with fps, channels, per-frame times and values, segments, method and
        params.  Floats are written in shortest round-trip form, so :meth:`from_json` gives
        the same values bit for bit."""
        return json.dumps(
            {
                "format": JSON_FORMAT,
                "fps": fps_string(self.fps),
                "channels": list(self.channels),
                "times": self.times.tolist(),
                "values": self.values.tolist(),
                "segments": [s.as_dict() for s in self.segments],
                "method": self.method,
                "params": self.params,
            },
            indent=1,
        )

    @classmethod
    def from_json(cls, path: str | Path) -> Tracks:
        """Read a tracks JSON file written by :meth:`to_json`.

        Raises LipstimError naming the file and the key for a malformed file.
        """
        path = Path(path)
        raw = read_input(path, "tracks")
        try:
            with parse_guard(str(path), "JSON"):
                data = json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise LipstimError(f"{path}: not valid JSON ({exc}); write it with to_json") from None
        if not isinstance(data, dict) or data.get("format") != JSON_FORMAT:
            raise LipstimError(f"{path}: key 'format' must be '{JSON_FORMAT}'")
        for key, kind in (("fps", str), ("channels", list), ("values", list), ("segments", list)):
            if not isinstance(data.get(key), kind):
                raise LipstimError(f"{path}: key '{key}' missing or not a {kind.__name__}")
        try:
            fps = parse_fps(data["fps"])
        except LipstimError as exc:
            raise LipstimError(f"{path}: key 'fps': {exc}") from None
        channels = tuple(str(c) for c in data["channels"])
        try:
            values = np.array(data["values"], dtype=np.float64).reshape(-1, len(channels))
        except (TypeError, ValueError):
            raise LipstimError(
                f"{path}: key 'values' must be one list of {len(channels)} numbers per frame"
            ) from None
        if not len(values) or len(values) != len(data["values"]):
            raise LipstimError(
                f"{path}: key 'values' must be one list of {len(channels)} numbers per frame"
            )
        segments = [_segment_from_dict(path, i, s) for i, s in enumerate(data["segments"])]
        try:
            out = cls(
                fps=fps,
                channels=channels,
                values=values,
                segments=segments,
                method=str(data.get("method", "")),
                params=data.get("params", {}),
            )
        except LipstimError as exc:
            raise LipstimError(f"{path}: {exc}") from None
        if "times" in data and data["times"] != out.times.tolist():
            raise LipstimError(f"{path}: key 'times' is not n / fps at {fps_string(fps)} fps")
        return out


def _segment_from_dict(path: Path, i: int, entry) -> Segment:
    """A Segment from :meth:`Segment.as_dict` output (``"AA1"`` -> symbol AA, stress 1)."""
    where = f"{path}: key 'segments[{i}]'"
    if not isinstance(entry, dict) or not isinstance(entry.get("symbol"), str):
        raise LipstimError(f"{where} must be an object with symbol, start, end")
    label = entry["symbol"]
    symbol, stress = (label[:-1], int(label[-1])) if label[-1:].isdigit() else (label, None)
    try:
        start, end = float(entry["start"]), float(entry["end"])
    except (KeyError, TypeError, ValueError):
        raise LipstimError(f"{where}: start and end must be numbers (seconds)") from None
    if not 0.0 <= start < end:
        raise LipstimError(f"{where}: needs 0 <= start < end, got {start!r}, {end!r}")
    return Segment(symbol, start, end, stress, entry.get("word"))
