"""The phoneme inventory (ARPAbet, with IPA and articulatory classes), loaded from TOML."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from visemes.datafiles import load_table

KINDS = (
    "vowel",
    "diphthong",
    "stop",
    "affricate",
    "fricative",
    "nasal",
    "liquid",
    "glide",
    "silence",
)
VOWEL_KINDS = ("vowel", "diphthong")
CONSONANT_KINDS = ("stop", "affricate", "fricative", "nasal", "liquid", "glide")


@dataclass(frozen=True)
class Phoneme:
    """One entry of the inventory.

    Attributes
    ----------
    symbol : str
        ARPAbet, no stress digit.
    ipa : str
        IPA transcription.
    kind : str
        One of :data:`KINDS`.
    place : str
        Place of articulation (``"bilabial"`` ...; ``"vowel"`` for vowels).
    voiced : bool
    height : str or None
        ``high | mid | low`` for vowels.
    rounded : bool
        Lip rounding for vowels.
    shorthand : str or None
        Its letters in the VCV shorthand (``"b"``, ``"th"``), if any.
    ipa_unstressed : str or None
        The IPA of the unstressed (stress 0) vowel where it differs from ``ipa``
        (``ə`` for AH0, ``ɚ`` for ER0).
    """

    symbol: str
    ipa: str
    kind: str
    place: str
    voiced: bool
    height: str | None = None
    rounded: bool = False
    shorthand: str | None = None
    ipa_unstressed: str | None = None

    @property
    def is_vowel(self) -> bool:
        return self.kind in VOWEL_KINDS

    @property
    def is_consonant(self) -> bool:
        """Any kind in :data:`CONSONANT_KINDS` (not a vowel, diphthong or silence)."""
        return self.kind in CONSONANT_KINDS


@lru_cache(maxsize=8)
def load_inventory(name_or_path: str | Path = "phonemes") -> dict[str, Phoneme]:
    """Load the inventory: ARPAbet symbol -> :class:`Phoneme`.

    Raises LipstimError naming the file and key on a malformed entry.
    """
    table = load_table("visemes", name_or_path)
    out: dict[str, Phoneme] = {}
    for symbol, entry in table.data.items():
        if not isinstance(entry, dict):
            raise table.error(symbol, "each phoneme must be a table")
        kind = entry.get("kind")
        if kind not in KINDS:
            raise table.error(f"{symbol}.kind", f"{kind!r} is not one of {', '.join(KINDS)}")
        for key in ("ipa", "place"):
            if not isinstance(entry.get(key), str):
                raise table.error(f"{symbol}.{key}", "missing or not a string")
        unstressed = entry.get("ipa_unstressed")
        if unstressed is not None and not isinstance(unstressed, str):
            raise table.error(f"{symbol}.ipa_unstressed", "must be a string")
        out[symbol] = Phoneme(
            symbol=symbol,
            ipa=entry["ipa"],
            kind=kind,
            place=entry["place"],
            voiced=bool(entry.get("voiced", False)),
            height=entry.get("height"),
            rounded=bool(entry.get("rounded", False)),
            shorthand=entry.get("shorthand"),
            ipa_unstressed=unstressed,
        )
    return out
