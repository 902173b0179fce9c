"""Exporting phonemes to common viseme inventories: MPEG-4's 14 visemes (plus none), Preston
Blair's mouth chart, and Rhubarb Lip Sync's shapes A-H and X.

The tables are data (``visemes/data/viseme_sets.toml``, with their references; a user's
table of the same form can be given by path).  These are for handing timings to other tools;
lipstim's own face is driven by the targets of :mod:`visemes.targets`, not by these classes.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from types import MappingProxyType

from visemes.datafiles import load_table
from visemes.errors import LipstimError
from visemes.inventory import load_inventory
from visemes.segments import SILENCE, Segment

SET_NAMES = ("mpeg4", "preston_blair", "rhubarb")


@dataclass(frozen=True)
class VisemeSet:
    """One inventory: ``visemes`` (name -> description), ``phonemes`` (ARPAbet, optionally with
    a stress digit, -> viseme), two-viseme ``diphthongs`` and their ``split`` fraction."""

    key: str
    title: str
    reference: str
    visemes: MappingProxyType
    phonemes: MappingProxyType
    diphthongs: MappingProxyType
    split: float

    def viseme(self, symbol: str, stress: int | None = None) -> str:
        """The viseme of one phoneme (``"sil"`` included)."""
        key = f"{symbol}{stress}" if stress is not None else symbol
        return self.phonemes.get(key, self.phonemes[symbol])


@dataclass(frozen=True)
class VisemeSegment:
    """A timed viseme: ``viseme`` from ``start`` to ``end`` (seconds), showing ``symbols``."""

    viseme: str
    start: float
    end: float
    symbols: tuple

    def as_dict(self) -> dict:
        return {
            "viseme": self.viseme,
            "start": round(self.start, 6),
            "end": round(self.end, 6),
            "symbols": list(self.symbols),
        }


@lru_cache(maxsize=8)
def load_viseme_set(name: str, path: str | Path = "viseme_sets") -> VisemeSet:
    """Load one set (``mpeg4``, ``preston_blair`` or ``rhubarb``; ``-`` may be written for
    ``_``) and check that every phoneme of the inventory, and silence, has a viseme."""
    key = name.replace("-", "_").lower()
    table = load_table("visemes", path)
    if key not in table.data:
        names = ", ".join(k.replace("_", "-") for k in table.data)
        raise LipstimError(f"unknown viseme set '{name}'; valid: {names}")
    section = table.section(key)
    visemes = table.section("visemes", key)
    phonemes = dict(table.section("phonemes", key))
    inventory = load_inventory()
    for sym, value in phonemes.items():
        base = sym[:-1] if sym[-1:].isdigit() else sym
        if base not in inventory:
            raise table.error(f"{key}.phonemes.{sym}", "not a phoneme of the inventory")
        if value not in visemes:
            raise table.error(f"{key}.phonemes.{sym}", f"'{value}' is not in [{key}.visemes]")
    missing = [s for s in inventory if s not in phonemes]
    if missing:
        raise table.error(f"{key}.phonemes", f"no viseme for {', '.join(missing)}")
    diphthongs = dict(section.get("diphthongs", {}))
    for sym, pair in diphthongs.items():
        if (
            sym not in inventory
            or not isinstance(pair, list)
            or len(pair) != 2
            or not all(v in visemes for v in pair)
        ):
            raise table.error(f"{key}.diphthongs.{sym}", "must be [first, second] viseme names")
    split = table.number(section, "split", key, lo=0.05, hi=0.95, default=0.5)
    if phonemes[SILENCE] != section.get("silence", phonemes[SILENCE]):
        raise table.error(f"{key}.silence", "must be the viseme of 'sil'")
    return VisemeSet(
        key,
        str(section.get("title", key)),
        str(section.get("reference", "")),
        MappingProxyType(dict(visemes)),
        MappingProxyType(phonemes),
        MappingProxyType(diphthongs),
        split,
    )


def to_visemes(segments: list[Segment], name: str, merge: bool = True) -> list[VisemeSegment]:
    """Timed visemes of timed phonemes.

    Parameters
    ----------
    segments : list of Segment
    name : str
        ``mpeg4``, ``preston_blair`` (``preston-blair``) or ``rhubarb``.
    merge : bool
        Join neighbouring segments that show the same viseme.

    Returns
    -------
    list of VisemeSegment
        Covering the same time span as ``segments``; a diphthong of a set with
        ``[SET.diphthongs]`` becomes two visemes (the first over ``split`` of its duration).
    """
    vset = load_viseme_set(name)
    out: list[VisemeSegment] = []

    def add(viseme, start, end, symbol):
        if merge and out and out[-1].viseme == viseme:
            last = out[-1]
            symbols = last.symbols if last.symbols[-1:] == (symbol,) else (*last.symbols, symbol)
            out[-1] = VisemeSegment(viseme, last.start, end, symbols)
        else:
            out.append(VisemeSegment(viseme, start, end, (symbol,)))

    for seg in segments:
        label = seg.label
        if seg.symbol in vset.diphthongs:
            first, second = vset.diphthongs[seg.symbol]
            cut = seg.start + vset.split * seg.duration
            add(first, seg.start, cut, label)
            add(second, cut, seg.end, label)
        else:
            add(vset.viseme(seg.symbol, seg.stress), seg.start, seg.end, label)
    return out
