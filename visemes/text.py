"""English text -> phonemes: words through CMUdict (or espeak-ng's letter-to-sound rules),
numbers spelled out, punctuation as pauses, and phonemes given inline.

Syntax (also in ``docs/inputs.md``):

- words are looked up case-insensitively; apostrophes are part of a word (``don't``), curly
  ones too; a hyphenated word not in the dictionary is looked up part by part;
- ``read(2)`` picks CMUdict's second pronunciation (``read(2)`` in the dictionary file is
  R IY1 D; plain ``read`` is the first, R EH1 D);
- ``{L IH1 P R IY2 D IH0 NG}`` gives phonemes inline, in ARPAbet or IPA (``{ˈlɪpɹidɪŋ}``);
  written right after a word (``lipreading{L IH1 P R IY2 D IH0 NG}``) it is that word's
  pronunciation and the word labels its segments;
- numbers are read as words (``42`` -> forty two, ``3.5`` -> three point five, ``21st`` ->
  twenty first; see :mod:`visemes.numbers`), ``&`` as "and", ``%`` as "percent";
- ``, ; :`` and a free-standing dash give a short pause, ``. ! ?`` a long one (``sil`` of the
  durations in ``durations.toml``, table ``[pause]``); pauses before the first word and after
  the last are dropped (the lead-in and lead-out silence are there); quotes and brackets are
  ignored;
- anything else (``@``, ``#`` ...) is an error naming the character and its position.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from functools import lru_cache
from types import MappingProxyType

from visemes.errors import LipstimError
from visemes.notation import Phonemes, from_ipa, is_arpabet_token, parse_arpabet
from visemes.numbers import number_token_to_words
from visemes.segments import SILENCE, Phone

G2P_NAMES = ("cmudict", "espeak")

_TOKEN = r"""
      (?P<space>\s+)
    | (?P<inline>\{[^{}]*\})
    | (?P<ordinal>\d+(?:st|nd|rd|th))(?![^\W\d_])
    | (?P<number>\d{1,3}(?:,\d{3})+(?:\.\d+)?|\d+(?:\.\d+)?)
    | (?P<word>[^\W\d_]+(?:['’-][^\W\d_]+)*['’]?)(?P<alt>\((?P<altnum>\d+)\))?(?P<attached>\{[^{}]*\})?
    | (?P<long>[.!?…]+)
    | (?P<short>[,;:—–]|-+)
    | (?P<quiet>["“”‘’'()\[\]])
    | (?P<symbol>[&%])
    """
_KINDS = ("space", "inline", "ordinal", "number", "word", "long", "short", "quiet", "symbol")
_SYMBOL_WORDS = MappingProxyType({"&": "and", "%": "percent"})


@lru_cache(maxsize=1)
def _token_pattern() -> re.Pattern:
    return re.compile(_TOKEN, re.VERBOSE)


def inline_phonemes(content: str, where: str) -> Phonemes:
    """The phonemes inside ``{...}``: ARPAbet if every token is an ARPAbet symbol, else IPA."""
    tokens = content.split()
    if not tokens:
        raise LipstimError(f"{where}: empty {{}}; write phonemes inside, e.g. {{L IH1 P}}")
    if all(is_arpabet_token(t) for t in tokens):
        return parse_arpabet(content)
    if any(t[:1].isascii() and t.upper() == t and t[-1:].isdigit() for t in tokens):
        parse_arpabet(content)  # raises, naming the bad ARPAbet token
    return from_ipa(content, where=f"{where}: ")


def phones_from_text(
    text: str,
    g2p: str = "cmudict",
    espeak_voice: str = "en-us",
) -> list[Phone]:
    """Phonemes of English text, with words and pauses.

    Parameters
    ----------
    text : str
        e.g. ``"Don't read(2) 42 words, please."``
    g2p : str
        ``"cmudict"`` (dictionary lookup) or ``"espeak"`` (espeak-ng's letter-to-sound rules).
    espeak_voice : str
        Voice for ``g2p="espeak"`` (its language decides the rules).

    Returns
    -------
    list of Phone
        Vowels with CMUdict's stress; pauses as ``Phone("sil", pause="short"|"long")``.

    Raises
    ------
    LipstimError
        For a word not in the dictionary (naming it and showing the inline syntax), an
        alternative out of range, or a character that cannot be read.
    """
    if g2p not in G2P_NAMES:
        raise LipstimError(f"unknown --g2p '{g2p}'; valid: {', '.join(G2P_NAMES)}")
    lookup = _cmudict_lookup if g2p == "cmudict" else _espeak_lookup(espeak_voice)
    phones: list[Phone] = []
    pending_pause: str | None = None
    word_index = 0

    def add_word(label: str | None, phonemes: Phonemes) -> None:
        nonlocal pending_pause, word_index
        if pending_pause and phones:
            phones.append(Phone(SILENCE, pause=pending_pause))
        pending_pause = None
        phones.extend(Phone(s, st, label, None, word_index) for s, st in phonemes)
        word_index += 1

    pos = 0
    while pos < len(text):
        m = _token_pattern().match(text, pos)
        if m is None:
            raise LipstimError(
                f"'{text[pos]}' (character {pos + 1} of '{text}') cannot be read as text; "
                "spell it out in words, or give phonemes inline as {AA1 B AA0}"
            )
        where = f"'{m.group(0)}' (character {pos + 1} of '{text}')"
        kind = next(k for k in _KINDS if m.group(k) is not None)
        if kind == "inline":
            add_word(None, inline_phonemes(m.group(0)[1:-1], where))
        elif kind == "word":
            word = m.group("word")
            if m.group("attached"):
                if m.group("alt"):
                    raise LipstimError(f"{where}: give either (N) or {{phonemes}}, not both")
                add_word(word, inline_phonemes(m.group("attached")[1:-1], where))
            else:
                alt = int(m.group("altnum")) if m.group("alt") else None
                for part, phonemes in lookup(word, alt, where):
                    add_word(part, phonemes)
        elif kind in ("number", "ordinal"):
            for w in number_token_to_words(m.group(0)) or []:
                for part, phonemes in lookup(w, None, where):
                    add_word(part, phonemes)
        elif kind == "symbol":
            for part, phonemes in lookup(_SYMBOL_WORDS[m.group(0)], None, where):
                add_word(part, phonemes)
        elif kind in ("short", "long"):
            if kind == "long" or pending_pause is None:
                pending_pause = kind
        pos = m.end()
    if not phones:
        raise LipstimError(f"no words in '{text}'")
    return phones


Lookup = Callable[[str, int | None, str], list[tuple[str, Phonemes]]]


def _cmudict_lookup(word: str, alt: int | None, where: str) -> list[tuple[str, Phonemes]]:
    """``word`` -> ``[(word or part, phonemes)]`` through CMUdict."""
    from visemes.dictionary import pronunciations

    candidates = [word, word.strip("'’")]
    for cand in candidates:
        entries = pronunciations(cand) if cand else []
        if entries:
            if alt is None:
                return [(word, entries[0])]
            if not 1 <= alt <= len(entries):
                raise LipstimError(
                    f"{where}: CMUdict has {len(entries)} pronunciation(s) of '{cand}', so "
                    f"choose {cand}(1) to {cand}({len(entries)})"
                )
            return [(word, entries[alt - 1])]
    if "-" in word and alt is None:
        parts = [p for p in word.split("-") if p]
        out = []
        for p in parts:
            out += _cmudict_lookup(p, None, where)
        return out
    raise LipstimError(_unknown_word_message(word, where))


def _unknown_word_message(word: str, where: str) -> str:
    guess = "L IH1 P R IY2 D IH0 NG"
    source = "for example"
    try:
        from visemes.espeak import g2p_word
        from visemes.notation import format_arpabet

        guess = format_arpabet(g2p_word(word))
        source = "espeak-ng's guess"
    except LipstimError:
        pass
    hint = ""
    from visemes.inventory import load_inventory
    from visemes.shorthand import parse_shorthand

    try:
        if word[:1].lower() not in "aeiou" or word[-1:].lower() not in "aeiou":
            raise LipstimError("not vowel-consonant-vowel")
        letters = {p.symbol: p.shorthand for p in load_inventory().values() if p.shorthand}
        spelled = "/".join(letters[sym] for sym, _ in parse_shorthand(word.lower()))
        hint = f"; for the VCV shorthand write it with slashes ({spelled})"
    except LipstimError:
        pass
    return (
        f"{where}: the word '{word}' is not in CMUdict; give its phonemes inline as "
        f"{word}{{{guess}}} ({source}), or use --g2p espeak{hint}"
    )


def _espeak_lookup(voice: str) -> Lookup:
    def lookup(word: str, alt: int | None, where: str) -> list[tuple[str, Phonemes]]:
        from visemes.espeak import g2p_word

        if alt is not None:
            raise LipstimError(
                f"{where}: alternative pronunciations (N) come from CMUdict; use --g2p cmudict "
                "or give the phonemes inline"
            )
        phonemes = g2p_word(word, voice)
        if not phonemes:
            raise LipstimError(f"{where}: espeak-ng gives no phonemes for '{word}'")
        return [(word, phonemes)]

    return lookup
