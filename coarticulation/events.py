"""Articulatory events of a track set, and its Praat TextGrid (phones and events tiers).

Events, in seconds:

* ``closure_onset:B`` and ``release:B`` for every bilabial (/p b m/): the start and end of
  the segment, where the blending methods hold (``waters-parke``) or centre
  (``cohen-massaro-1993``) the closure;
* ``peak_opening:AA`` for every vowel: the frame inside the vowel with the largest jaw
  opening (the first such frame on a tie).

This is the one implementation; the stimulus pipeline writes the same events into its
sidecar and TextGrid.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from coarticulation.tracks import Tracks
from visemes.inventory import load_inventory
from visemes.segments import SILENCE
from visemes.textgrid import write_textgrid as write

OPENING_CHANNEL = "jaw_deg"


def events_of(tracks: Tracks) -> list[tuple[float, str]]:
    """Closure onset and release of each bilabial, peak opening of each vowel (seconds),
    sorted by time."""
    inventory = load_inventory()
    events = []
    jaw = tracks.channel(OPENING_CHANNEL)
    times = tracks.times
    for seg in tracks.segments:
        if seg.symbol == SILENCE:
            continue
        phoneme = inventory[seg.symbol]
        if phoneme.place == "bilabial" and phoneme.kind in ("stop", "nasal"):
            events += [
                (seg.start, f"closure_onset:{seg.symbol}"),
                (seg.end, f"release:{seg.symbol}"),
            ]
        elif phoneme.is_vowel:
            inside = (times >= seg.start) & (times < seg.end)
            if inside.any():
                k = np.flatnonzero(inside)[np.argmax(jaw[inside])]
                events.append((float(times[k]), f"peak_opening:{seg.symbol}"))
    return sorted(events)


def write_textgrid(path: str | Path, tracks: Tracks) -> Path:
    """Write ``tracks``' phones tier and events tier as a Praat TextGrid, atomically.

    The grid ends with the last frame, ``n_frames / fps`` taken to the microsecond as the
    segment times are (unrounded, 30000/1001 fps would leave a sub-microsecond empty
    interval after the last phone)."""
    end = round(float(tracks.n_frames / tracks.fps), 6)
    return write(path, tracks.segments, events_of(tracks), end=end)
