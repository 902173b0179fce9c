"""The default duration model: phoneme class and stress, a speaking-rate factor, lead-in and
lead-out silence.  Its numbers are data (``visemes/data/durations.toml``)."""

from __future__ import annotations

from pathlib import Path

from visemes.datafiles import load_table
from visemes.errors import LipstimError
from visemes.inventory import VOWEL_KINDS, load_inventory
from visemes.segments import SILENCE, Phone, Segment

_STRESS_KEYS = {0: "unstressed", 1: "primary", 2: "secondary"}


def time_phonemes(
    phonemes: list[tuple[str, int | None]],
    rate: float = 1.0,
    table: str | Path = "durations",
    words: list[str | None] | None = None,
    pauses: list[str | None] | None = None,
) -> list[Segment]:
    """Give each phoneme a duration and return contiguous :class:`Segment` s.

    Parameters
    ----------
    phonemes : list of (ARPAbet symbol, stress or None)
        ``("sil", None)`` is a pause inside the utterance.
    rate : float
        Speaking-rate factor, 0.25..4 (2 = twice as fast: every phoneme half as long).
    table : str or Path
        Duration table by name or path.
    words : list, optional
        The word of each phoneme.
    pauses : list, optional
        For each ``sil`` entry, ``"short"`` or ``"long"`` (table ``[pause]``; default short).

    Returns
    -------
    list of Segment
        Lead-in silence, the phonemes, lead-out silence; times in seconds, rounded to 1 µs.
    """
    if not 0.25 <= rate <= 4.0:
        raise LipstimError(f"speaking rate {rate:g} is outside 0.25..4 (1 = normal)")
    data = load_table("visemes", table)
    classes = data.section("class")
    stress = data.section("stress")
    silence = data.section("silence")
    inventory = load_inventory()
    t = data.number(silence, "lead_in", "silence", lo=0.0, hi=10.0)
    lead_out = data.number(silence, "lead_out", "silence", lo=0.0, hi=10.0)
    out = [Segment(SILENCE, 0.0, t)] if t > 0 else []
    phonemes = list(phonemes)
    for i, (symbol, st) in enumerate(phonemes):
        ph = inventory.get(symbol)
        if ph is None:
            raise LipstimError(f"unknown ARPAbet symbol '{symbol}' at position {i + 1}")
        if ph.kind == "silence":
            kind = (pauses[i] if pauses else None) or "short"
            dur = data.number(data.section("pause"), kind, "pause", lo=0.0, hi=10.0)
            if dur <= 0:
                continue
        else:
            dur = data.number(classes, ph.kind, "class", lo=0.005, hi=5.0)
            if ph.kind in VOWEL_KINDS:
                key = _STRESS_KEYS.get(st if st is not None else 1, "primary")
                dur *= data.number(stress, key, "stress", lo=0.05, hi=5.0)
            dur /= rate
        end = round(t + dur, 6)
        word = words[i] if words and ph.kind != "silence" else None
        if ph.kind == "silence" and out and out[-1].symbol == SILENCE:
            out[-1] = Segment(SILENCE, out[-1].start, end)
        else:
            out.append(Segment(symbol, t, end, st if ph.kind in VOWEL_KINDS else None, word))
        t = end
    if lead_out > 0:
        if out and out[-1].symbol == SILENCE:
            out[-1] = Segment(SILENCE, out[-1].start, round(t + lead_out, 6))
        else:
            out.append(Segment(SILENCE, t, round(t + lead_out, 6)))
    return out


def time_phones(phones: list[Phone], rate: float = 1.0, table: str | Path = "durations"):
    """:func:`time_phonemes` for :class:`Phone` s (their words and pause kinds)."""
    return time_phonemes(
        [(p.symbol, p.stress) for p in phones],
        rate=rate,
        table=table,
        words=[p.word for p in phones],
        pauses=[p.pause for p in phones],
    )


def lead_silence(table: str | Path = "durations") -> tuple[float, float]:
    """The lead-in and lead-out silence (seconds) of the duration table."""
    data = load_table("visemes", table)
    silence = data.section("silence")
    return (
        data.number(silence, "lead_in", "silence", lo=0.0, hi=10.0),
        data.number(silence, "lead_out", "silence", lo=0.0, hi=10.0),
    )
