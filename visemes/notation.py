"""Phoneme notations: ARPAbet as CMUdict writes it, and IPA, with a lossless mapping both ways.

ARPAbet
    Space-separated symbols (``"S P IY1 CH"``); a vowel carries a stress digit, 0 (none),
    1 (primary) or 2 (secondary).  Lower case is accepted.

IPA (the convention; also in ``docs/inputs.md``)
    Output (:func:`to_ipa`) writes each phoneme's canonical IPA from ``phonemes.toml``, with
    the stress mark ``ˈ`` (1) or ``ˌ`` (2) *immediately before the stressed vowel*, unstressed
    AH and ER as ``ə`` and ``ɚ``, and a syllable break ``.`` between two phonemes that would
    otherwise read back as one (T SH -> ``t.ʃ``, not CH; AO IH -> ``ɔ.ɪ``, not OY).

    Input (:func:`from_ipa`) is tokenised longest match first, so ``tʃ``, ``dʒ`` and the
    diphthongs ``aɪ aʊ eɪ oʊ ɔɪ`` are single phonemes; tie bars (``t͡ʃ``) are accepted.  A stress
    mark applies to the *next vowel*, wherever it stands before it, so ``ˈspiːtʃ`` (mark at the
    start of the syllable, as the IPA Handbook writes it) and ``spˈiːtʃ`` (before the vowel, as
    espeak-ng writes it) both read S P IY1 CH.  A vowel without a mark is unstressed (0),
    except where the caller says stress is unknown (TextGrid labels).  Length and other narrow
    diacritics are dropped; variant spellings (``ɒ ɾ ʔ ɫ g r`` ...) are data (``ipa.toml``).

Round trip: ``from_ipa(to_ipa(p)) == p`` for every phoneme sequence whose vowels all carry a
stress digit (tested for every symbol and every pair of symbols).
"""

from __future__ import annotations

import unicodedata
from collections.abc import Iterable, Sequence
from functools import lru_cache
from types import MappingProxyType

from visemes.datafiles import load_table
from visemes.errors import LipstimError
from visemes.inventory import load_inventory
from visemes.segments import SILENCE

STRESS_MARKS = MappingProxyType({"ˈ": 1, "'": 1, "ˌ": 2})
_MARK_OUT = MappingProxyType({1: "ˈ", 2: "ˌ"})

Phonemes = list[tuple[str, int | None]]


# --- ARPAbet ------------------------------------------------------------------------------


def arpabet_token(token: str, where: str = "") -> tuple[str, int | None]:
    """One ARPAbet token (``"IY1"``, ``"b"``) -> ``(symbol, stress)``.

    A vowel without a digit gets stress None (unknown); a consonant with a digit is an error.
    ``where`` follows the token in error messages (e.g. ``" (position 2 of 'AA1 QQ')"``).
    """
    inventory = load_inventory()
    symbol, stress = token.strip().upper(), None
    if symbol[-1:].isdigit():
        symbol, stress = symbol[:-1], int(symbol[-1])
        if stress not in (0, 1, 2):
            raise LipstimError(f"'{token}'{where}: stress digit must be 0, 1 or 2")
    if symbol not in inventory or symbol == SILENCE:
        raise LipstimError(
            f"'{token}'{where} is not an ARPAbet phoneme; "
            f"valid: {', '.join(s for s in inventory if s != SILENCE)}"
        )
    if not inventory[symbol].is_vowel:
        if stress is not None:
            raise LipstimError(f"'{token}'{where}: only vowels carry a stress digit")
        return symbol, None
    return symbol, stress


def is_arpabet_token(token: str) -> bool:
    """True if ``token`` is one ARPAbet phoneme (any case, optional stress digit)."""
    try:
        arpabet_token(token)
    except LipstimError:
        return False
    return True


def parse_arpabet(text: str) -> Phonemes:
    """Parse a space-separated ARPAbet string (``"AA1 B AA0"``), stress digits optional.

    A vowel without a digit gets primary stress (1).  Raises :class:`LipstimError` naming the
    unknown symbol and its position.
    """
    out = []
    for pos, tok in enumerate(text.split(), start=1):
        symbol, stress = arpabet_token(tok, where=f" (position {pos} of '{text}')")
        if stress is None and load_inventory()[symbol].is_vowel:
            stress = 1
        out.append((symbol, stress))
    if not out:
        raise LipstimError("no phonemes given")
    return out


def format_arpabet(phonemes: Iterable[tuple[str, int | None]]) -> str:
    """``[("S", None), ("IY", 1)]`` -> ``"S IY1"`` (CMUdict's spelling)."""
    return " ".join(f"{s}{st}" if st is not None else s for s, st in phonemes)


# --- IPA ----------------------------------------------------------------------------------


@lru_cache(maxsize=4)
def _ipa_tables(labels: bool) -> tuple[dict[str, tuple[tuple[str, int | None], ...]], dict]:
    """IPA text -> ARPAbet ``((symbol, inherent stress), ...)``, and the character classes.

    ``labels`` adds the whole-label aliases (MFA's ``aj aw ej ow ɔj``).
    """
    inventory = load_inventory()
    data = load_table("visemes", "ipa")
    table: dict[str, tuple[tuple[str, int | None], ...]] = {}
    for ph in inventory.values():
        if ph.kind == "silence":
            continue
        table[ph.ipa] = ((ph.symbol, None),)
        if ph.ipa_unstressed:
            table[ph.ipa_unstressed] = ((ph.symbol, 0),)
    sections = ["aliases", "label_aliases"] if labels else ["aliases"]
    for section in sections:
        for key, value in data.section(section).items():
            if not isinstance(value, str) or not value.split():
                raise data.error(f"{section}.{key}", "must be a string of ARPAbet symbols")
            phones = []
            for tok in value.split():
                try:
                    symbol, stress = arpabet_token(tok)
                except LipstimError as exc:
                    raise data.error(f"{section}.{key}", str(exc)) from None
                phones.append((symbol, stress))
            table[unicodedata.normalize("NFC", key)] = tuple(phones)
    chars = data.section("characters")
    classes = {
        name: frozenset(chars.get(name, [])) for name in ("strip", "syllabic", "ignore", "ties")
    }
    return table, classes


@lru_cache(maxsize=1)
def ipa_letters() -> frozenset[str]:
    """The non-ASCII characters of the IPA tables (and the marks ˈ ˌ ː) that mark a string
    as IPA rather than English text; ``ç`` is left out (façade)."""
    table, _ = _ipa_tables(True)
    chars = {c for key in table for c in key if not c.isascii()} | {"ˈ", "ˌ", "ː"}
    chars.discard("ç")
    return frozenset(chars)


def from_ipa(text: str, unmarked: int | None = 0, where: str = "", label: bool = False) -> Phonemes:
    """Read an IPA string into ``[(ARPAbet symbol, stress), ...]``.

    Parameters
    ----------
    text : str
        IPA, e.g. ``"ˈspiːtʃ"``, ``"/spˈitʃ/"``, ``"t͡ʃ"``.
    unmarked : int or None
        Stress of a vowel that has no mark and no inherent stress: 0 (the IPA convention) or
        None (unknown, e.g. one phone label of a forced aligner).
    where : str
        Prefix for error messages (file and line).
    label : bool
        Also accept whole-label aliases (MFA's ``aj``, ``aw`` ...) when ``text`` is exactly one.

    Raises
    ------
    LipstimError
        Naming an unknown character and its position, a stress mark with no vowel after it,
        or two stress marks before one vowel.
    """
    inventory = load_inventory()
    table, classes = _ipa_tables(label)
    s = unicodedata.normalize("NFC", text.strip())
    for tie in classes["ties"]:
        s = s.replace(tie, "")
    if label and s in table:
        return [
            (sym, _stress_for(sym, inherent, None, unmarked, inventory))
            for sym, inherent in table[s]
        ]
    longest = max(len(k) for k in table)
    out: Phonemes = []
    pending: int | None = None
    pending_at = 0
    i = 0
    while i < len(s):
        ch = s[i]
        if ch in STRESS_MARKS:
            if pending is not None:
                raise LipstimError(
                    f"{where}two stress marks (characters {pending_at + 1} and {i + 1} of "
                    f"'{text}') before one vowel; keep one"
                )
            pending, pending_at = STRESS_MARKS[ch], i
            i += 1
            continue
        if ch in classes["ignore"]:
            i += 1
            continue
        for n in range(min(longest, len(s) - i), 0, -1):
            key = s[i : i + n]
            if key in table:
                break
        else:
            known = " ".join(sorted({p.ipa for p in inventory.values() if p.ipa}))
            raise LipstimError(
                f"{where}'{ch}' (character {i + 1} of '{text}') is not an IPA symbol lipstim "
                f"reads; use one of {known} (variants: visemes/data/ipa.toml)"
            )
        i += n
        syllabic = False
        while i < len(s) and (s[i] in classes["strip"] or s[i] in classes["syllabic"]):
            syllabic = syllabic or s[i] in classes["syllabic"]
            i += 1
        phones = list(table[key])
        if syllabic and len(phones) == 1 and not inventory[phones[0][0]].is_vowel:
            phones = [("ER", 0)] if phones[0][0] == "R" else [("AH", 0), phones[0]]
        for sym, inherent in phones:
            if inventory[sym].is_vowel:
                out.append((sym, _stress_for(sym, inherent, pending, unmarked, inventory)))
                pending = None
            else:
                out.append((sym, None))
    if pending is not None:
        raise LipstimError(
            f"{where}the stress mark at character {pending_at + 1} of '{text}' has no vowel "
            "after it; put it before the stressed syllable or vowel"
        )
    if not out:
        raise LipstimError(f"{where}no phonemes in the IPA string '{text}'")
    return out


def _stress_for(sym, inherent, mark, unmarked, inventory) -> int | None:
    if not inventory[sym].is_vowel:
        return None
    if mark is not None:
        return mark
    return inherent if inherent is not None else unmarked


def ipa_symbol(symbol: str, stress: int | None = None) -> str:
    """The IPA of one phoneme with its stress mark (``("IY", 1)`` -> ``"ˈi"``); ``"sil"``
    for silence."""
    if symbol == SILENCE:
        return SILENCE
    ph = load_inventory()[symbol]
    if not ph.is_vowel or stress is None:
        return ph.ipa
    if stress == 0:
        return ph.ipa_unstressed or ph.ipa
    return _MARK_OUT[stress] + ph.ipa


def to_ipa(phonemes: str | Sequence[tuple[str, int | None]]) -> str:
    """ARPAbet (a string ``"S P IY1 CH"`` or ``[(symbol, stress), ...]``) -> IPA ``"spˈitʃ"``.

    See the module docstring for the convention.  Silence is not a phoneme and is refused.
    """
    if isinstance(phonemes, str):
        phonemes = [
            arpabet_token(t, f" (position {k} of '{phonemes}')")
            for k, t in enumerate(phonemes.split(), start=1)
        ]
    parts: list[str] = []
    previous: tuple[str, int | None] | None = None
    for symbol, stress in phonemes:
        if symbol == SILENCE:
            raise LipstimError("silence ('sil') has no IPA; split the sequence at pauses")
        text = ipa_symbol(symbol, stress)
        if previous is not None and _would_merge(previous, (symbol, stress)):
            parts.append(".")
        parts.append(text)
        previous = (symbol, stress)
    return "".join(parts)


@lru_cache(maxsize=4096)
def _would_merge(a: tuple[str, int | None], b: tuple[str, int | None]) -> bool:
    """True if IPA(a) + IPA(b) would not read back as the two symbols a, b."""
    joined = ipa_symbol(*a) + ipa_symbol(*b)
    try:
        back = [sym for sym, _ in from_ipa(joined)]
    except LipstimError:
        return True
    return back != [a[0], b[0]]
