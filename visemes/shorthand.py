"""The VCV shorthand: ``"a/b/a"`` (or ``"aba"``) read as phonemes, never looked up as a word.

Vowels a->AA, i->IY, u->UW, e->EH, o->OW; consonants by their usual letters plus th dh sh zh
ch j ng (see ``visemes/data/phonemes.toml``, key ``shorthand``).  Vowels get primary stress
(1): a VCV token is read as two equally stressed syllables.  This is an interpretation; the
stress only affects the default durations.
"""

from __future__ import annotations

from visemes.errors import LipstimError
from visemes.inventory import load_inventory


def shorthand_table() -> dict[str, str]:
    """Shorthand letters -> ARPAbet symbol, from the inventory."""
    return {p.shorthand: p.symbol for p in load_inventory().values() if p.shorthand}


def looks_like_shorthand(text: str) -> bool:
    """True if ``text`` is written as shorthand: contains '/' and only shorthand tokens."""
    return "/" in text and all(tok.strip().lower() in shorthand_table() for tok in text.split("/"))


def parse_shorthand(text: str) -> list[tuple[str, int | None]]:
    """Parse ``"a/b/a"`` or ``"aba"`` into ``[(ARPAbet, stress), ...]``.

    Without slashes the string is split greedily, longest symbol first (``"atha"`` ->
    a, th, a).  Raises :class:`LipstimError` naming an unknown token and its position.
    """
    table = shorthand_table()
    inventory = load_inventory()
    text = text.strip()
    if not text:
        raise LipstimError("empty phoneme string; write for example 'a/b/a'")
    if "/" in text:
        tokens = [t.strip().lower() for t in text.split("/")]
        symbols = []
        for pos, tok in enumerate(tokens, start=1):
            if tok not in table:
                raise LipstimError(
                    f"'{tok}' (position {pos} of '{text}') is not a shorthand phoneme; "
                    f"valid: {', '.join(sorted(table))}"
                )
            symbols.append(table[tok])
    else:
        symbols = []
        i = 0
        low = text.lower()
        longest = max(len(k) for k in table)
        while i < len(low):
            for n in range(longest, 0, -1):
                if low[i : i + n] in table:
                    symbols.append(table[low[i : i + n]])
                    i += n
                    break
            else:
                raise LipstimError(
                    f"'{text[i]}' (character {i + 1} of '{text}') is not a shorthand phoneme; "
                    f"valid: {', '.join(sorted(table))}"
                )
    return [(s, 1 if inventory[s].is_vowel else None) for s in symbols]
