"""Praat TextGrids, the one module that uses praatio."""

from __future__ import annotations

import os
from pathlib import Path

from visemes.segments import Segment


def write_textgrid(
    path: str | Path,
    segments: list[Segment],
    events: list[tuple[float, str]] | None = None,
    end: float | None = None,
) -> Path:
    """Write a long-format TextGrid with a ``phones`` interval tier (ARPAbet with stress) and,
    if given, an ``events`` point tier; atomically (temporary name, then rename)."""
    from praatio import textgrid

    path = Path(path)
    xmax = max(end or 0.0, segments[-1].end)
    tg = textgrid.Textgrid()
    entries = [(round(s.start, 6), round(s.end, 6), s.label) for s in segments]
    tg.addTier(textgrid.IntervalTier("phones", entries, 0.0, xmax))
    if events:
        tg.addTier(
            textgrid.PointTier("events", [(round(t, 6), lab) for t, lab in events], 0.0, xmax)
        )
    tmp = path.with_name(f".{path.name}.partial-{os.getpid()}")
    try:
        tg.save(str(tmp), format="long_textgrid", includeBlankSpaces=True)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path
