"""espeak-ng's phoneme mnemonics as ARPAbet, and aligning espeak-ng's phoneme events with the
phonemes lipstim asked it to say.  Pure Python: the library itself is behind
:mod:`visemes.espeak`.

The table is data (``visemes/data/espeak.toml``).  Alignment is needed because espeak-ng
applies its own phonological rules while it synthesises (an unstressed /ɛ/ may become [ə], a
final [l] may take no time of its own, a glide [;] may be appended), so its events are not
always one per requested phoneme.  :func:`align` keeps the *requested* phonemes and takes the
times from the events:

1. each event lasts from its start to the next event's start (the last to the audio end); an
   event that maps to several ARPAbet symbols is split into equal parts, and one that maps to
   none (``;``) is added to the event before it; adjacent pauses are merged;
2. the requested and the produced symbol sequences are aligned (``difflib.SequenceMatcher``):
   matching and equal-length substituted runs take their events' times one to one; unequal
   substituted runs share their events' span equally; pauses espeak-ng added stay as ``sil``;
   other phonemes it added give their time to the phoneme before them;
3. a requested phoneme that received no time (or none at all) takes an equal share of the
   phoneme before it (after it, at the start).

The result is contiguous from sample 0 to the last sample.
"""

from __future__ import annotations

from dataclasses import dataclass
from difflib import SequenceMatcher
from functools import lru_cache
from types import MappingProxyType

from visemes.datafiles import load_table
from visemes.errors import LipstimError
from visemes.inventory import load_inventory
from visemes.notation import arpabet_token
from visemes.segments import SILENCE, Phone

ESPEAK_STRESS = MappingProxyType({"'": 1, ",": 2, "%": 0})
PAUSE_NAMES = ("||", "|")


@dataclass(frozen=True)
class EspeakTable:
    """The mnemonic tables: espeak name -> ARPAbet tuples, and ARPAbet -> espeak name."""

    to_arpabet: dict
    from_arpabet: dict
    origin: str


@lru_cache(maxsize=4)
def load_espeak_table(name_or_path: str = "espeak") -> EspeakTable:
    """Load and validate ``espeak.toml`` (every ARPAbet phoneme must have a mnemonic)."""
    data = load_table("visemes", name_or_path)
    to_arpabet: dict[str, tuple[tuple[str, int | None], ...]] = {}
    for name, value in data.section("to_arpabet").items():
        if not isinstance(value, str):
            raise data.error(f"to_arpabet.{name}", "must be a string of ARPAbet symbols")
        try:
            to_arpabet[name] = tuple(arpabet_token(t) for t in value.split())
        except LipstimError as exc:
            raise data.error(f"to_arpabet.{name}", str(exc)) from None
    from_arpabet: dict[str, str] = {}
    for key, value in data.section("from_arpabet").items():
        if not isinstance(value, str) or value not in to_arpabet:
            raise data.error(f"from_arpabet.{key}", "must be a mnemonic listed in [to_arpabet]")
        from_arpabet[key] = value
    missing = [s for s in load_inventory() if s != SILENCE and s not in from_arpabet]
    if missing:
        raise data.error("from_arpabet", f"no mnemonic for {', '.join(missing)}")
    return EspeakTable(to_arpabet, from_arpabet, data.origin)


def is_pause(name: str) -> bool:
    """espeak-ng pause names: ``_``, ``_:``, ``_!``, ``_|`` ... and ``||``."""
    return name.startswith("_") or name in PAUSE_NAMES


def mnemonic_to_arpabet(
    token: str, where: str = "", table: EspeakTable | None = None
) -> list[tuple[str, int | None]]:
    """One espeak-ng phoneme (``"'i:"``, ``"aI3"``, ``"_:"``) -> ``[(ARPAbet, stress), ...]``.

    A pause gives ``[("sil", None)]``; ``;`` gives ``[]``.  Vowels: the first takes
    espeak-ng's stress mark, the others (and unmarked ones) 0 unless the table says otherwise.
    """
    table = table or load_espeak_table()
    stress = None
    name = token
    while name[:1] in ESPEAK_STRESS and len(name) > 1:
        stress = ESPEAK_STRESS[name[0]]
        name = name[1:]
    if is_pause(name):
        return [(SILENCE, None)]
    if name not in table.to_arpabet:
        raise LipstimError(
            f"{where}espeak-ng phoneme '{name}' has no ARPAbet reading in {table.origin}; "
            "add it to [to_arpabet]"
        )
    inventory = load_inventory()
    out = []
    for symbol, fixed in table.to_arpabet[name]:
        if inventory[symbol].is_vowel:
            st = stress if stress is not None else (fixed if fixed is not None else 0)
            stress = None
            out.append((symbol, st if st is not None else 0))
        else:
            out.append((symbol, None))
    return out


def mnemonics_to_phonemes(text: str, where: str = "") -> list[tuple[str, int | None]]:
    """A space-separated mnemonic string (``"s p 'i: tS"``) -> ARPAbet, pauses dropped."""
    out = []
    for tok in text.split():
        out += [p for p in mnemonic_to_arpabet(tok, where) if p[0] != SILENCE]
    return out


def espeak_input(phones: list[Phone], table: EspeakTable | None = None) -> str:
    """The text to give espeak-ng (with ``espeakPHONEMES``) to say exactly ``phones``.

    Each word becomes one ``[[...]]`` group with its mnemonics joined by ``|`` (so T + SH is
    never read as CH); a short pause becomes ``,`` and a long one ``.`` between groups.
    """
    table = table or load_espeak_table()
    inventory = load_inventory()
    groups: list[str] = []
    current: list[str] = []
    current_word: object = object()

    def flush():
        if current:
            groups.append("[[" + "|".join(current) + "]]")
            current.clear()

    for ph in phones:
        if ph.symbol == SILENCE:
            flush()
            groups.append("." if ph.pause == "long" else ",")
            current_word = object()
            continue
        if ph.word_index != current_word:
            flush()
            current_word = ph.word_index
        key = f"{ph.symbol}{ph.stress}" if ph.stress is not None else ph.symbol
        name = table.from_arpabet.get(key, table.from_arpabet[ph.symbol])
        mark = {1: "'", 2: ","}.get(ph.stress, "") if inventory[ph.symbol].is_vowel else ""
        current.append(mark + name)
    flush()
    text = ""
    for g in groups:
        if g in (",", "."):
            text += g
        else:
            text += (" " if text else "") + g
    return text


@dataclass
class Unit:
    """A stretch of synthesised audio: ARPAbet symbol (or sil) and sample range [start, end)."""

    symbol: str
    start: int
    end: int


def events_to_units(events: list[tuple[str, int]], n_samples: int) -> list[Unit]:
    """espeak-ng phoneme events ``[(mnemonic, start sample), ...]`` -> contiguous units
    covering ``[0, n_samples)`` (step 1 of the module docstring)."""
    units: list[Unit] = []
    events = sorted(events, key=lambda e: e[1])
    first = min(max(events[0][1], 0), n_samples) if events else n_samples
    if first > 0:
        units.append(Unit(SILENCE, 0, first))
    for k, (name, start) in enumerate(events):
        start = min(max(start, 0), n_samples)
        end = events[k + 1][1] if k + 1 < len(events) else n_samples
        end = min(max(end, start), n_samples)
        symbols = [s for s, _ in mnemonic_to_arpabet(name)]
        if not symbols:
            if units:
                units[-1].end = end
            else:
                units.append(Unit(SILENCE, start, end))
            continue
        for j, sym in enumerate(symbols):
            a = start + (end - start) * j // len(symbols)
            b = start + (end - start) * (j + 1) // len(symbols)
            units.append(Unit(sym, a, b))
    merged: list[Unit] = []
    for u in units:
        if merged and u.symbol == SILENCE and merged[-1].symbol == SILENCE:
            merged[-1].end = u.end
        else:
            merged.append(u)
    return merged


def align(requested: list[Phone], units: list[Unit]) -> list[tuple[Phone, int, int]]:
    """Give each requested phone a sample range from the units (steps 2 and 3 of the module
    docstring).  Returns ``[(phone, start, end), ...]`` contiguous over the units' span, with
    the pauses espeak-ng added (``Phone("sil")``) included."""
    if not units:
        raise LipstimError("espeak-ng produced no audio for this input")
    items: list[list] = []  # [phone, start or None, end or None]
    a = [p.symbol for p in requested]
    b = [u.symbol for u in units]
    for tag, i1, i2, j1, j2 in SequenceMatcher(None, a, b, autojunk=False).get_opcodes():
        if tag == "equal" or (tag == "replace" and i2 - i1 == j2 - j1):
            for i, j in zip(range(i1, i2), range(j1, j2), strict=True):
                items.append([requested[i], units[j].start, units[j].end])
        elif tag == "replace":
            lo, hi, n = units[j1].start, units[j2 - 1].end, i2 - i1
            for k, i in enumerate(range(i1, i2)):
                items.append([requested[i], lo + (hi - lo) * k // n, lo + (hi - lo) * (k + 1) // n])
        elif tag == "insert":
            for j in range(j1, j2):
                u = units[j]
                if u.symbol == SILENCE:
                    items.append([Phone(SILENCE), u.start, u.end])
                elif items and items[-1][2] is not None:
                    items[-1][2] = u.end
                elif items:  # the phone before got no time of its own: it takes this
                    items[-1][1], items[-1][2] = u.start, u.end
                else:
                    items.append([None, u.start, u.end])  # given to the next phone below
        else:  # delete: asked for, not produced
            items.extend([requested[i], None, None] for i in range(i1, i2))
    # Orphan time at the very start (an added phoneme before anything requested).
    if items and items[0][0] is None:
        start = items.pop(0)[1]
        if items and items[0][1] is not None:
            items[0][1] = start
    # Zero-length items get no time of their own: drop silences, re-time phonemes.
    cleaned = []
    for it in items:
        if it[1] is not None and it[2] - it[1] <= 0:
            if it[0].symbol == SILENCE:
                continue
            it[1] = it[2] = None
        cleaned.append(it)
    _fill_untimed(cleaned)
    # Contiguity: each item starts where the one before ends.
    cleaned[0][1] = units[0].start
    for k in range(1, len(cleaned)):
        cleaned[k][1] = cleaned[k - 1][2]
    cleaned[-1][2] = units[-1].end
    out: list[tuple[Phone, int, int]] = []
    for ph, s, e in cleaned:
        if out and ph.symbol == SILENCE and out[-1][0].symbol == SILENCE:
            out[-1] = (out[-1][0], out[-1][1], e)
        else:
            out.append((ph, s, e))
    return out


def _fill_untimed(items: list[list]) -> None:
    """Runs of phones without times take equal shares of the timed phone before (or after)."""
    k = 0
    while k < len(items):
        if items[k][1] is not None:
            k += 1
            continue
        r2 = k
        while r2 < len(items) and items[r2][1] is None:
            r2 += 1
        if k > 0:
            donor, run = k - 1, list(range(k - 1, r2))
        elif r2 < len(items):
            donor, run = r2, list(range(k, r2 + 1))
        else:
            raise LipstimError("espeak-ng produced no timed phonemes for this input")
        lo, hi, n = items[donor][1], items[donor][2], len(run)
        for m, idx in enumerate(run):
            items[idx][1] = lo + (hi - lo) * m // n
            items[idx][2] = lo + (hi - lo) * (m + 1) // n
        k = r2 + 1
