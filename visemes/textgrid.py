"""Praat TextGrids, the one module that uses praatio: writing the phones and events tiers of a
stimulus (and any further interval tiers, such as its blinks), reading forced-aligner output
(long or short format, UTF-8 or UTF-16) into segments, and reading one interval tier as it is.
Reading checks the file first with :mod:`visemes.textgrid_scan`, which knows the lines, so
every error names the file and the line."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path

from visemes.errors import LipstimError
from visemes.inputfiles import read_input
from visemes.segments import SILENCE, Segment


def write_textgrid(
    path: str | Path,
    segments: list[Segment],
    events: list[tuple[float, str]] | None = None,
    end: float | None = None,
    intervals: Mapping[str, Sequence[tuple[float, float, str]]] | None = None,
) -> Path:
    """Write a long-format TextGrid with a ``phones`` interval tier (ARPAbet with stress) and,
    if given, an ``events`` point tier; atomically (temporary name, then rename).

    ``intervals`` adds one interval tier per name, after those two, in the mapping's order:
    ``(start, end, label)`` in seconds (rounded to 1 µs as the phones are), in time order and
    not overlapping; the time between them is written as empty intervals, and a tier with
    no intervals is one empty interval.

    Without segments (tracks rendered without phonemes) the phones tier is one unlabelled
    interval from 0 to ``end``."""
    from praatio import textgrid

    path = Path(path)
    xmax = max(end or 0.0, segments[-1].end if segments else 0.0)
    if xmax <= 0:
        raise LipstimError(f"TextGrid {path}: nothing to write (no segments and no end time)")
    tg = textgrid.Textgrid()
    entries = [(round(s.start, 6), round(s.end, 6), s.label) for s in segments]
    tg.addTier(textgrid.IntervalTier("phones", entries, 0.0, xmax))
    if events:
        tg.addTier(
            textgrid.PointTier("events", [(round(t, 6), lab) for t, lab in events], 0.0, xmax)
        )
    for name, entries in (intervals or {}).items():
        rows = [(round(a, 6), round(b, 6), label) for a, b, label in entries]
        tg.addTier(textgrid.IntervalTier(name, rows, 0.0, xmax))
    tmp = path.with_name(f".{path.name}.partial-{os.getpid()}")
    try:
        tg.save(str(tmp), format="long_textgrid", includeBlankSpaces=True)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def read_textgrid(
    path: str | Path,
    tier: str | None = None,
    word_tier: str | None = None,
    spn: str = "error",
) -> list[Segment]:
    """Timed segments from a Praat TextGrid (e.g. from the Montreal Forced Aligner).

    Parameters
    ----------
    path : str or Path
        Long or short text format, UTF-8 or UTF-16 (with or without BOM).
    tier : str, optional
        The phone tier's name.  Default: ``phones`` (or ``phone``, any case), else the one tier
        named ``SPEAKER - phones`` (MFA with several speakers).
    word_tier : str, optional
        The word tier's name.  Default: ``words``/``word`` or the matching ``SPEAKER - words``;
        without one, segments have no word.
    spn : str
        What to do with ``spn`` (spoken noise, MFA's label for a word it could not align):
        ``"error"`` (default; the alignment has a hole) or ``"silence"`` (read it as ``sil``).

    Returns
    -------
    list of Segment
        Contiguous from 0 to the tier's end (seconds, as written in the file).  Empty
        intervals, ``sil``, ``sp`` (see :mod:`visemes.labels`) and gaps are ``sil``; adjacent
        silences are merged.  A label of several phonemes (``n̩`` = AH0 N) is split into equal
        parts (cut times rounded to 1 µs).  Labels may be ARPAbet (stress digits kept) or IPA (stress None).

    Raises
    ------
    LipstimError
        One line naming the file and line: malformed file, unknown tier, overlapping or
        reversed intervals, unknown phone label, ``spn`` under ``spn="error"``.
    """

    from visemes.labels import SPN_POLICIES, LabelReader, is_noise_label, is_silence_label

    if spn not in SPN_POLICIES:
        raise LipstimError(f"unknown --spn '{spn}'; valid: {', '.join(SPN_POLICIES)}")
    origin, text, grid = _scan(path)
    parsed = _parse(text, origin)
    phones = _choose_tier(grid, tier, "phones", origin, required=True)
    words = _choose_tier(
        grid, word_tier, "words", origin, required=word_tier is not None, like=phones
    )
    for t in (phones, words):
        if t is not None and t.cls != "IntervalTier":
            raise LipstimError(
                f"{origin}, line {t.line}: tier '{t.name}' is a point tier; phones and words "
                "must be interval tiers"
            )
    p_entries = _praatio_entries(parsed, phones, origin)
    w_entries = _praatio_entries(parsed, words, origin) if words else []
    reader = LabelReader(e.label for e in p_entries)
    segments: list[Segment] = []

    def add(symbol, start, end, stress=None, word=None):
        if symbol == SILENCE and segments and segments[-1].symbol == SILENCE:
            segments[-1] = Segment(SILENCE, segments[-1].start, end)
        else:
            segments.append(Segment(symbol, start, end, stress, word))

    t = 0.0
    for k, e in enumerate(p_entries, start=1):
        start, end, label = e.start, e.end, e.label
        where = f"{origin}, line {e.label_line}"
        if end <= start:
            raise LipstimError(
                f"{origin}, line {e.end_line}: interval {k} of tier '{phones.name}' ends "
                f"({end:g} s) at or before it starts ({start:g} s)"
            )
        if start < t - 1e-9:
            raise LipstimError(
                f"{origin}, line {e.line}: interval {k} of tier '{phones.name}' starts at "
                f"{start:g} s, before the previous one ends ({t:g} s); intervals must not "
                "overlap"
            )
        if start > t + 1e-9:
            add(SILENCE, t, start)
        word = _word_at(w_entries, 0.5 * (start + end))
        if is_noise_label(label):
            if spn == "error":
                said = f" '{word}'" if word else ""
                raise LipstimError(
                    f"{where}: interval {k} of tier '{phones.name}' is 'spn' (spoken noise: the "
                    f"aligner had no pronunciation for the word{said}); add the word to the "
                    "aligner's dictionary and re-align, or pass --spn silence to read it as "
                    "silence"
                )
            add(SILENCE, start, end)
        elif is_silence_label(label):
            add(SILENCE, start, end)
        else:
            parts = reader.read(label, f"{where}, tier '{phones.name}'")
            n = len(parts)
            cuts = [start] + [round(start + (end - start) * j / n, 6) for j in range(1, n)]
            for j, (symbol, stress) in enumerate(parts):
                add(symbol, cuts[j], end if j == n - 1 else cuts[j + 1], stress, word)
        t = end
    if phones.xmax > t + 1e-9:
        add(SILENCE, t, phones.xmax)
    if all(seg.symbol == SILENCE for seg in segments):
        what = "no intervals" if not p_entries else "only silence (empty, sil or sp intervals)"
        raise LipstimError(f"{origin}, line {phones.line}: tier '{phones.name}' has {what}: no "
                           "phone to say; give the tier of the aligned phones (--tier)")  # fmt: skip
    return segments


def read_interval_tier(path: str | Path, name: str) -> list[tuple[float, float, str]]:
    """The intervals of tier ``name`` as written, ``(start, end, label)`` in seconds, empty
    intervals included (a stimulus's ``blinks`` tier, for instance).

    Raises LipstimError naming the file (and line): no such tier, a point tier, a file that
    praatio reads differently from its layout."""

    origin, text, grid = _scan(path)
    tier = _choose_tier(grid, name, "phones", origin, required=True)
    if tier.cls != "IntervalTier":
        raise LipstimError(f"{origin}, line {tier.line}: tier '{name}' is not an interval tier")
    parsed = _parse(text, origin)
    return [(e.start, e.end, e.label) for e in _praatio_entries(parsed, tier, origin)]


def _scan(path):
    """``(origin, text, grid)`` of a TextGrid file: read, decoded and its layout scanned
    (errors name the file and line)."""
    from visemes.textgrid_scan import decode_textgrid, scan_textgrid

    path = Path(path)
    origin = str(path)
    raw = read_input(path, "textgrid")
    text = decode_textgrid(raw, origin)
    return origin, text, scan_textgrid(text, origin)


def _parse(text: str, origin: str):
    """praatio's reading of a scanned TextGrid's text (empty intervals included)."""
    from praatio.utilities import textgrid_io

    try:
        return textgrid_io.parseTextgridStr(text, includeEmptyIntervals=True)
    except Exception as exc:  # praatio raises bare exceptions (AttributeError, ValueError ...)
        raise LipstimError(
            f"{origin}: the file follows Praat's format but praatio cannot read its layout "
            f"({type(exc).__name__}; e.g. a short-format file needs Praat's blank third line); "
            "re-save it from Praat with 'Save as text file...'"
        ) from None


def _choose_tier(grid, name, default, origin, required, like=None):
    """The tier called ``name``, or the default one (``phones``/``words``)."""
    names = [t.name for t in grid.tiers]
    if name is not None:
        for t in grid.tiers:
            if t.name == name:
                return t
        raise LipstimError(
            f"{origin}: no tier named '{name}'; its tiers are: {', '.join(names) or 'none'}"
        )
    singular = default[:-1]
    for t in grid.tiers:
        if t.name.strip().lower() in (default, singular):
            return t
    suffixed = [t for t in grid.tiers if t.name.lower().endswith(f" - {default}")]
    if like is not None:
        prefix = like.name[: -len("phones")] if like.name.lower().endswith("phones") else None
        suffixed = [t for t in suffixed if prefix is None or t.name.startswith(prefix)]
    if len(suffixed) == 1:
        return suffixed[0]
    if not required:
        return None
    option = "--tier" if default == "phones" else "--word-tier"
    raise LipstimError(
        f"{origin}: no '{default}' tier; its tiers are: {', '.join(names) or 'none'}; "
        f"name the {singular} tier with {option} NAME"
    )


def _praatio_entries(parsed, tier, origin):
    """The tier's intervals as praatio read them, checked against the scan (same count, same
    times and labels), with the scan's line numbers."""
    matches = [t for t in parsed["tiers"] if t["name"] == tier.name]
    entries = matches[0]["entries"] if matches else None
    if entries is None or len(entries) != len(tier.entries):
        raise LipstimError(
            f"{origin}, line {tier.line}: praatio reads tier '{tier.name}' differently from the "
            "file's layout; re-save it from Praat with 'Save as text file...'"
        )
    out = []
    for entry, scanned in zip(entries, tier.entries, strict=True):
        try:
            p_start, p_end, p_label = float(entry[0]), float(entry[1]), str(entry[2])
        except (TypeError, ValueError):
            p_start, p_end, p_label = None, None, ""
        if (p_start, p_end, p_label.strip()) != (
            scanned.start,
            scanned.end,
            scanned.label.strip(),
        ):
            raise LipstimError(
                f"{origin}, line {scanned.line}: praatio reads this interval of tier "
                f"'{tier.name}' as {tuple(entry)!r}; re-save the file from Praat with 'Save as "
                "text file...'"
            )
        out.append(replace(scanned, start=p_start, end=p_end, label=p_label))
    return out


def _word_at(entries, t):
    """The label of the non-silent word interval containing time ``t``."""
    from visemes.labels import is_noise_label, is_silence_label

    for e in entries:
        if e.start <= t < e.end:
            if is_silence_label(e.label) or is_noise_label(e.label):
                return None
            return e.label.strip()
    return None
