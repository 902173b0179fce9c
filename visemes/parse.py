"""One entry point: any supported input text -> timed segments."""

from __future__ import annotations

from visemes.durations import time_phonemes
from visemes.errors import LipstimError
from visemes.inventory import load_inventory
from visemes.segments import Segment
from visemes.shorthand import parse_shorthand


def parse_arpabet(text: str) -> list[tuple[str, int | None]]:
    """Parse a space-separated ARPAbet string (``"AA1 B AA0"``), stress digits optional."""
    inventory = load_inventory()
    out = []
    for pos, tok in enumerate(text.split(), start=1):
        symbol, stress = tok.upper(), None
        if symbol[-1:].isdigit():
            symbol, stress = symbol[:-1], int(symbol[-1])
            if stress not in (0, 1, 2):
                raise LipstimError(f"'{tok}' (position {pos}): stress digit must be 0, 1 or 2")
        if symbol not in inventory or symbol == "sil":
            raise LipstimError(
                f"'{tok}' (position {pos} of '{text}') is not an ARPAbet phoneme; "
                f"valid: {', '.join(s for s in inventory if s != 'sil')}"
            )
        if inventory[symbol].is_vowel and stress is None:
            stress = 1
        out.append((symbol, stress if inventory[symbol].is_vowel else None))
    if not out:
        raise LipstimError("no phonemes given")
    return out


def segments_from_input(text: str, rate: float = 1.0) -> list[Segment]:
    """Timed segments from a VCV shorthand (``a/b/a``, ``aba``) or an ARPAbet string.

    ARPAbet is recognised by upper case without slashes (``"AA1 B AA1"``);
    everything else is read as shorthand.  Text through CMUdict comes with the visemes issue.
    """
    stripped = text.strip()
    if "/" not in stripped and stripped == stripped.upper():
        phonemes = parse_arpabet(stripped)
    else:
        phonemes = parse_shorthand(stripped)
    return time_phonemes(phonemes, rate=rate)
