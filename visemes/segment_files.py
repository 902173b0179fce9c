"""Explicit segment lists: a CSV (``symbol,start,end[,word]``) or JSON file with the timing.

CSV: one segment per row; an optional header row naming the columns (``symbol,start,end,word``
in any order); blank rows and rows starting with ``#`` are skipped.  JSON: a list of objects
with ``symbol``, ``start``, ``end`` and optionally ``word`` (what ``lipstim phonemes --json``
prints), or an object holding such a list under ``segments`` or ``phonemes`` (a stimulus
sidecar).  Times are seconds.

Symbols are ARPAbet (stress digits kept) or IPA, one phoneme per row, read as
:mod:`visemes.labels` reads aligner labels; ``sil`` (and the other silence labels) is silence.
The list must start at 0 and be contiguous: each segment starts where the one before ends
(within 1 µs), ends after it starts, and every error names the file and the line.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

from visemes.errors import LipstimError
from visemes.inputfiles import parse_guard, read_input
from visemes.labels import LabelReader, is_noise_label, is_silence_label
from visemes.segments import SILENCE, Segment

TOLERANCE = 1e-6
COLUMNS = ("symbol", "start", "end", "word")


def read_segments(path: str | Path) -> list[Segment]:
    """Read a ``.csv`` or ``.json`` segment list (format chosen by the file's suffix).

    Returns
    -------
    list of Segment
        In file order, contiguous from 0.
    """
    path = Path(path)
    origin = str(path)
    try:
        text = read_input(path, "segments").decode("utf-8-sig")
    except UnicodeDecodeError:
        raise LipstimError(f"{origin}: not UTF-8 text; save the file as UTF-8") from None
    suffix = path.suffix.lower()
    if suffix == ".json":
        with parse_guard(origin, "JSON"):
            rows = _json_rows(text, origin)
    elif suffix in (".csv", ".txt"):
        rows = _csv_rows(text, origin)
    else:
        raise LipstimError(f"{origin}: a segment list must be a .csv or .json file")
    if not rows:
        raise LipstimError(f"{origin}: no segments")
    return _validate(rows, origin)


def _csv_rows(text: str, origin: str) -> list[tuple[int, dict]]:
    reader = csv.reader(io.StringIO(text))
    columns: tuple[str, ...] | None = None
    rows = []
    for cells in reader:
        line = reader.line_num
        cells = [c.strip() for c in cells]
        if not any(cells) or cells[0].startswith("#"):
            continue
        if columns is None and not rows and any(c.lower() in COLUMNS for c in cells):
            names = tuple(c.lower() for c in cells)
            unknown = [c for c in names if c not in COLUMNS]
            if unknown or not {"symbol", "start", "end"} <= set(names):
                raise LipstimError(
                    f"{origin}, line {line}: the header must name the columns symbol, start, "
                    f"end and optionally word (got {', '.join(cells)})"
                )
            columns = names
            continue
        use = columns or COLUMNS
        allowed = (len(use) - 1, len(use)) if use[-1] == "word" else (len(use),)
        if len(cells) not in allowed:
            raise LipstimError(
                f"{origin}, line {line}: expected {' or '.join(map(str, allowed))} values "
                f"({','.join(use)}), got {len(cells)}"
            )
        row = dict(zip(use, cells, strict=False))
        for key in ("start", "end"):
            try:
                row[key] = float(row[key])
            except ValueError:
                raise LipstimError(
                    f"{origin}, line {line}: {key} '{row[key]}' is not a number of seconds"
                ) from None
        rows.append((line, row))
    return rows


def _json_rows(text: str, origin: str) -> list[tuple[int, dict]]:
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise LipstimError(f"{origin}, line {exc.lineno}: invalid JSON ({exc.msg})") from None
    if isinstance(data, dict):
        key = next((k for k in ("segments", "phonemes") if isinstance(data.get(k), list)), None)
        if key is None:
            raise LipstimError(
                f"{origin}: expected a list of segments (or an object with a 'segments' list)"
            )
        data = data[key]
    if not isinstance(data, list):
        raise LipstimError(f"{origin}: expected a list of segment objects")
    lines = _element_lines(text, len(data))
    rows = []
    for k, item in enumerate(data):
        line = lines[k]
        if not isinstance(item, dict):
            raise LipstimError(
                f"{origin}, line {line}: segment {k + 1} must be an object with symbol, start, end"
            )
        for key in ("symbol", "start", "end"):
            if key not in item:
                raise LipstimError(f"{origin}, line {line}: segment {k + 1} has no '{key}'")
        row = {"symbol": item["symbol"], "word": item.get("word")}
        if not isinstance(row["symbol"], str):
            raise LipstimError(f"{origin}, line {line}: 'symbol' must be a string")
        for key in ("start", "end"):
            value = item[key]
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise LipstimError(
                    f"{origin}, line {line}: '{key}' must be a number of seconds, got {value!r}"
                )
            row[key] = float(value)
        if row["word"] is not None and not isinstance(row["word"], str):
            raise LipstimError(f"{origin}, line {line}: 'word' must be a string")
        rows.append((line, row))
    return rows


def _element_lines(text: str, count: int) -> list[int]:
    """The line of each element of the segment list, found by scanning for the ``{`` that
    opens it (JSON decoders do not report positions of values)."""
    starts = []
    depth, in_string, escape, line = 0, False, False, 1
    list_depth = None
    for ch in text:
        if ch == "\n":
            line += 1
        if in_string:
            if escape:
                escape = False
            elif ch == "\\":
                escape = True
            elif ch == '"':
                in_string = False
            continue
        if ch == '"':
            in_string = True
        elif ch in "[{":
            if ch == "{" and list_depth is not None and depth == list_depth:
                starts.append(line)
            depth += 1
            if ch == "[" and list_depth is None:
                list_depth = depth
        elif ch in "]}":
            depth -= 1
    starts += [line] * (count - len(starts))
    return starts[:count]


def _validate(rows: list[tuple[int, dict]], origin: str) -> list[Segment]:
    reader = LabelReader(r["symbol"] for _, r in rows)
    out: list[Segment] = []
    previous_end = 0.0
    for k, (line, row) in enumerate(rows, start=1):
        where = f"{origin}, line {line}"
        start, end, label = row["start"], row["end"], row["symbol"]
        if not (math.isfinite(start) and math.isfinite(end)):
            raise LipstimError(f"{where}: times must be finite numbers")
        if end <= start:
            raise LipstimError(
                f"{where}: segment {k} ends ({end:g} s) at or before it starts ({start:g} s)"
            )
        if start > previous_end + TOLERANCE:
            raise LipstimError(
                f"{where}: gap from {previous_end:g} s to {start:g} s before segment {k}; add a "
                f"'sil' segment {previous_end:g},{start:g} or fix the times"
            )
        if start < previous_end - TOLERANCE:
            raise LipstimError(
                f"{where}: segment {k} starts at {start:g} s, before the previous one ends "
                f"({previous_end:g} s); segments must not overlap"
            )
        if is_noise_label(label):
            raise LipstimError(f"{where}: 'spn' (spoken noise) is not a phoneme; write 'sil'")
        word = row.get("word") or None
        if is_silence_label(label):
            out.append(Segment(SILENCE, previous_end, end))
        else:
            parts = reader.read(label, where)
            if len(parts) != 1:
                raise LipstimError(
                    f"{where}: '{label}' is {len(parts)} phonemes; give one phoneme per segment"
                )
            symbol, stress = parts[0]
            out.append(Segment(symbol, previous_end, end, stress, word))
        previous_end = end
    return out
