"""Rendering a tracks file (``lipstim render TRACKS.csv -o out.mp4``): reading it, checking it
against what the face can show, and giving it phonemes.

A tracks file is what ``lipstim tracks`` writes, or a stimulus's ``NAME.tracks.csv``, perhaps
edited: ``.csv`` (``time`` then one column per channel, one row per frame; the frame rate is
inferred from the times unless given) or ``.json`` (``lipstim-tracks/1``, with its frame rate
and segments).  :func:`read_tracks_file` checks, naming the file, line (CSV) or key (JSON) and
column:

* every cell is a finite number and the times are n / fps (:meth:`Tracks.from_csv`);
* every column is a channel lipstim knows (the target table's and the rules table's, the
  eyelid channels that blinks write, 0..1, and the face's muscles); an unknown one is an
  error listing the valid ones;
* every value of a channel with a declared range (``visemes/data/targets.toml``) lies in it.

A CSV has no phonemes; :func:`with_phonemes` gives it some from a text (timed by the default
model), a TextGrid, a segment list or a stimulus sidecar (``.json`` with ``phonemes``).
Without them the video is the same, and the TextGrid's phones tier is one unlabelled interval.
"""

from __future__ import annotations

from dataclasses import replace
from fractions import Fraction
from pathlib import Path

import numpy as np

from coarticulation.tracks import Tracks
from visemes.errors import LipstimError
from visemes.segments import SILENCE, Segment

SUFFIXES = (".csv", ".json")


def read_tracks_file(path: str | Path, fps: str | Fraction | None = None, face=None) -> Tracks:
    """Read and check a tracks ``.csv`` or ``.json`` (see the module docstring).

    ``fps`` checks a CSV's times against that rate (default: inferred from them); a JSON
    file carries its own.  ``face`` (a :class:`~stimuli.face.face.Face`) adds its muscles to
    the known channels.
    """
    from coarticulation.blinks import CHANNELS as LID_CHANNELS
    from coarticulation.rules import track_channels
    from visemes.targets import Channel

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise LipstimError(f"tracks file '{path}' must end in .csv or .json")
    if not path.is_file():
        raise LipstimError(f"no tracks file {path}")
    tracks = Tracks.from_csv(path, fps=fps) if suffix == ".csv" else Tracks.from_json(path)
    known = {c.name: c for c in track_channels()}
    for name in LID_CHANNELS:  # a stimulus's own tracks carry its blinks
        known.setdefault(name, Channel(name, 0.0, 0.0, 1.0, "fraction"))
    valid = list(known) + [m for m in (face.muscle_names if face else ()) if m not in known]
    seen = set()
    for j, name in enumerate(tracks.channels):
        column = f"column '{name}'" if suffix == ".csv" else f"key 'channels[{j}]' ('{name}')"
        if name in seen:
            raise LipstimError(f"{path}, {column}: appears twice")
        seen.add(name)
        if name not in valid:
            raise LipstimError(
                f"{path}, {column}: not a channel lipstim knows; valid: {', '.join(valid)}"
            )
        ch = known.get(name)
        if ch is None:
            continue
        values = tracks.values[:, j]
        bad = np.flatnonzero((values < ch.lo) | (values > ch.hi))
        if bad.size:
            n = int(bad[0])
            where = f"line {n + 2}, column '{name}'" if suffix == ".csv" else f"key 'values[{n}]'"
            raise LipstimError(
                f"{path}, {where}: {float(values[n])!r} is outside {name}'s range {ch.lo:g} to "
                f"{ch.hi:g} {ch.unit}"
            )
    return tracks


def phonemes_from(source: str | Path, rate: float = 1.0) -> tuple[list[Segment], str]:
    """Segments from ``source`` and what it was: a ``.TextGrid``, a ``.csv``/``.json``
    segment list or stimulus sidecar (:mod:`visemes.segment_files`), else an input text
    (``a/b/a``, ARPAbet) timed by the default model at ``rate``."""
    text = str(source)
    path = Path(text)
    if path.suffix.lower() == ".textgrid":
        from visemes.textgrid import read_textgrid

        return read_textgrid(path), f"TextGrid {path}"
    if path.suffix.lower() in (".csv", ".json"):
        if not path.is_file():
            raise LipstimError(f"--phonemes: no file {path}")
        from visemes.segment_files import read_segments

        return read_segments(path), f"segment list {path}"
    from visemes.parse import segments_from_input

    return segments_from_input(text, rate=rate), f"input '{text}' (default timing, rate {rate:g})"


def with_phonemes(tracks: Tracks, segments: list[Segment], origin: str = "--phonemes") -> Tracks:
    """``tracks`` with ``segments`` as its phonemes.  They must end by the tracks' end
    (``n_frames / fps``, to the microsecond); a trailing silence is stretched (or added) to
    reach it."""
    if not segments:
        raise LipstimError(f"{origin}: no segments")
    end = round(float(Fraction(tracks.n_frames) / tracks.fps), 6)
    last = segments[-1]
    if last.end > end + 1e-6:
        raise LipstimError(
            f"{origin}: the phonemes run to {last.end:g} s but the tracks end at {end:g} s "
            f"({tracks.n_frames} frames at {tracks.fps} fps); give phonemes for these frames"
        )
    segments = list(segments)
    if last.end < end - 1e-6:
        if last.symbol == SILENCE:
            segments[-1] = replace(last, end=end)
        else:
            segments.append(Segment(SILENCE, last.end, end))
    return Tracks(
        tracks.fps, tracks.channels, tracks.values, segments, tracks.method, tracks.params
    )
