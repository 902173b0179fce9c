"""A light, line-aware reading of Praat TextGrid text files, to find and report errors.

praatio (used by :mod:`visemes.textgrid` to read the file) reports problems without line
numbers, and its short-format reader silently stops at a malformed entry.  This scanner reads
the file the way Praat describes its text format
(https://www.fon.hum.uva.nl/praat/manual/TextGrid_file_formats.html): the data are a flat
sequence of numbers, texts in double quotes (``""`` inside a text is one quote) and flags
(``<exists>``); everything else (``xmin =``, ``item [1]:``, numbers in square brackets, and
``!`` comments to the end of a line) is commentary.  So the long and the short format are read
by the same code, and every error names the line.

Stricter than Praat in one way: a number must be a plain decimal number (``0.25``, ``1e-3``);
``0.3x`` is an error, where Praat would read 0.3.
"""

from __future__ import annotations

import codecs
from dataclasses import dataclass, field

from visemes.errors import LipstimError


@dataclass(frozen=True)
class Token:
    """One datum: ``kind`` is ``"num"``, ``"text"``, ``"flag"`` or ``"bad"`` (a malformed
    number); ``line`` is 1-based."""

    kind: str
    value: object
    line: int


@dataclass(frozen=True)
class Entry:
    """One interval (or point: ``start == end``) with the lines of its start, end and label."""

    start: float
    end: float
    label: str
    line: int
    end_line: int
    label_line: int


@dataclass
class ScannedTier:
    """One tier: class (``IntervalTier`` or ``TextTier``), name, span, and its
    :class:`Entry` s."""

    cls: str
    name: str
    xmin: float
    xmax: float
    line: int
    entries: list = field(default_factory=list)


@dataclass
class ScannedGrid:
    """The whole file: span and tiers."""

    xmin: float
    xmax: float
    tiers: list


def decode_textgrid(raw: bytes, origin: str) -> str:
    """Bytes -> text: UTF-8 (with or without BOM) or UTF-16 (LE/BE, with or without BOM)."""
    if raw.startswith(b"ooBinaryFile"):
        raise LipstimError(
            f"{origin}: a binary TextGrid; save it from Praat with 'Save as text file...'"
        )
    try:
        if raw.startswith(codecs.BOM_UTF8):
            return raw[3:].decode("utf-8")
        if raw.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)):
            return raw.decode("utf-16")
        if len(raw) >= 2 and raw[0] == 0 and raw[1] != 0:
            return raw.decode("utf-16-be")
        if len(raw) >= 2 and raw[1] == 0 and raw[0] != 0:
            return raw.decode("utf-16-le")
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise LipstimError(
            f"{origin}, line {line}: not UTF-8 or UTF-16 text (byte {exc.start}); save the file "
            "as UTF-8 or UTF-16"
        ) from None


def tokens(text: str, origin: str) -> list[Token]:
    """The data tokens of a Praat text file, each with its line."""
    out: list[Token] = []
    i, line, n = 0, 1, len(text)
    while i < n:
        c = text[i]
        if c == "\n":
            line += 1
            i += 1
        elif c.isspace():
            i += 1
        elif c == '"':
            start_line, j, parts = line, i + 1, []
            while True:
                k = text.find('"', j)
                if k < 0:
                    multi = next((t for t in out if t.kind == "text" and "\n" in t.value), None)
                    hint = (
                        f" (the text starting on line {multi.line} runs over several lines: is "
                        "its closing quote missing?)"
                        if multi
                        else ""
                    )
                    raise LipstimError(
                        f'{origin}, line {start_line}: a text opened with " is never closed'
                        f'{hint}; close it with " (a quote inside a text is written "")'
                    )
                parts.append(text[j:k])
                line += text.count("\n", j, k)
                if k + 1 < n and text[k + 1] == '"':
                    parts.append('"')
                    j = k + 2
                    continue
                i = k + 1
                break
            out.append(Token("text", "".join(parts), start_line))
        elif c == "!":
            k = text.find("\n", i)
            i = n if k < 0 else k
        elif c == "[":
            k = text.find("]", i)
            if k < 0 or "\n" in text[i:k]:
                raise LipstimError(f"{origin}, line {line}: '[' without ']' on the same line")
            i = k + 1
        elif c == "<":
            k = text.find(">", i)
            if k < 0 or "\n" in text[i:k]:
                raise LipstimError(f"{origin}, line {line}: '<' without '>' on the same line")
            out.append(Token("flag", text[i : k + 1], line))
            i = k + 1
        elif c == "=":
            i += 1
        else:
            j = i
            while j < n and not text[j].isspace() and text[j] not in '"!=':
                j += 1
            word = text[i:j]
            if c in "+-.0123456789":
                try:
                    out.append(Token("num", float(word), line))
                except ValueError:
                    out.append(Token("bad", word, line))
            i = j
    return out


class _Cursor:
    def __init__(self, toks: list[Token], origin: str):
        self.toks, self.pos, self.origin = toks, 0, origin

    def error(self, line: int, problem: str) -> LipstimError:
        return LipstimError(f"{self.origin}, line {line}: {problem}")

    def take(self, kind: str, what: str) -> Token:
        if self.pos >= len(self.toks):
            last = self.toks[-1].line if self.toks else 1
            raise self.error(last, f"the file ends where {what} was expected (truncated?)")
        tok = self.toks[self.pos]
        self.pos += 1
        if tok.kind == "bad":
            raise self.error(tok.line, f"'{tok.value}' is not a number ({what})")
        if tok.kind != kind:
            shown = f'"{tok.value}"' if tok.kind == "text" else str(tok.value)
            raise self.error(tok.line, f"expected {what}, found {shown}")
        return tok

    def count(self, what: str) -> tuple[int, int]:
        tok = self.take("num", what)
        if tok.value != int(tok.value) or tok.value < 0:
            raise self.error(tok.line, f"{what} must be a whole number, got {tok.value:g}")
        return int(tok.value), tok.line


def scan_textgrid(text: str, origin: str) -> ScannedGrid:
    """Read the structure of a TextGrid text file, raising a one-line error with the line
    number at the first thing that is wrong."""
    cur = _Cursor(tokens(text, origin), origin)
    head = cur.take("text", 'the file type "ooTextFile"')
    if not str(head.value).startswith("ooTextFile"):
        raise cur.error(head.line, f'not a Praat text file (file type "{head.value}")')
    cls = cur.take("text", 'the object class "TextGrid"')
    if cls.value != "TextGrid":
        raise cur.error(cls.line, f'the object class is "{cls.value}", not "TextGrid"')
    xmin = cur.take("num", "the TextGrid's start time (xmin)").value
    xmax = cur.take("num", "the TextGrid's end time (xmax)").value
    flag = cur.take("flag", "<exists> or <absent>")
    tiers: list[ScannedTier] = []
    if flag.value == "<absent>":
        return ScannedGrid(xmin, xmax, tiers)
    if flag.value != "<exists>":
        raise cur.error(flag.line, f"expected <exists> or <absent>, found {flag.value}")
    n_tiers, _ = cur.count("the number of tiers")
    for t in range(1, n_tiers + 1):
        kind = cur.take("text", f'tier {t}\'s class ("IntervalTier" or "TextTier")')
        if kind.value not in ("IntervalTier", "TextTier"):
            raise cur.error(
                kind.line,
                f'tier {t} has class "{kind.value}"; expected "IntervalTier" or "TextTier"',
            )
        name = cur.take("text", f"tier {t}'s name").value
        tier = ScannedTier(
            kind.value,
            name,
            cur.take("num", f"tier '{name}' start time").value,
            cur.take("num", f"tier '{name}' end time").value,
            kind.line,
        )
        n, _ = cur.count(f"tier '{name}' size")
        for k in range(1, n + 1):
            if tier.cls == "IntervalTier":
                what = f"interval {k} of tier '{name}'"
                start = cur.take("num", f"{what}: start time (xmin)")
                end = cur.take("num", f"{what}: end time (xmax)")
                label = cur.take("text", f'{what}: its text in "quotes"')
                tier.entries.append(
                    Entry(start.value, end.value, label.value, start.line, end.line, label.line)
                )
            else:
                what = f"point {k} of tier '{name}'"
                time = cur.take("num", f"{what}: time")
                label = cur.take("text", f'{what}: its mark in "quotes"')
                tier.entries.append(
                    Entry(time.value, time.value, label.value, time.line, time.line, label.line)
                )
        tiers.append(tier)
    if cur.pos < len(cur.toks):
        extra = cur.toks[cur.pos]
        raise cur.error(
            extra.line,
            f"unexpected data after the last tier ({n_tiers} tiers were declared); "
            "check the tier count (size) and the interval counts",
        )
    return ScannedGrid(xmin, xmax, tiers)
