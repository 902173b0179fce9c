"""Phonemes before and after timing: :class:`Phone` (what is said) and :class:`Segment` (when).

Every input notation (shorthand, ARPAbet, IPA, text) becomes a list of :class:`Phone`; every
timing source (the default duration model, a TextGrid, espeak-ng, a segment list) produces a
list of :class:`Segment`.
"""

from __future__ import annotations

from dataclasses import dataclass

SILENCE = "sil"
PAUSE_KINDS = ("short", "long")


@dataclass(frozen=True)
class Phone:
    """One phoneme (or pause) to be said, before it has times.

    Attributes
    ----------
    symbol : str
        ARPAbet symbol without stress digit, or ``"sil"`` for a pause.
    stress : int or None
        0, 1 or 2 for vowels (None: not known), None for consonants and pauses.
    word : str or None
        The word it belongs to, as the user wrote it.
    pause : str or None
        For a pause (``symbol == "sil"``): ``"short"`` (after , ; :) or ``"long"``
        (after . ! ?); its duration is data (``durations.toml``, table ``[pause]``).
    word_index : int or None
        Which word of the text (0, 1, ...) it belongs to; None if not from text.  Two words
        spelled the same are told apart by it.
    """

    symbol: str
    stress: int | None = None
    word: str | None = None
    pause: str | None = None
    word_index: int | None = None


@dataclass(frozen=True)
class Segment:
    """One phoneme with its timing.

    Attributes
    ----------
    symbol : str
        ARPAbet symbol without stress digit (``"AA"``), or ``"sil"`` for silence.
    start, end : float
        Seconds from the start of the stimulus, ``0 <= start < end``.
    stress : int or None
        CMUdict stress (0 none, 1 primary, 2 secondary) for vowels, else None.
    word : str or None
        The word this phoneme belongs to, when known.
    """

    symbol: str
    start: float
    end: float
    stress: int | None = None
    word: str | None = None

    @property
    def duration(self) -> float:
        """Length in seconds."""
        return self.end - self.start

    @property
    def midpoint(self) -> float:
        """Centre time in seconds."""
        return 0.5 * (self.start + self.end)

    @property
    def label(self) -> str:
        """ARPAbet with stress digit as CMUdict writes it (``"AA1"``), or the bare symbol."""
        return f"{self.symbol}{self.stress}" if self.stress is not None else self.symbol

    def as_dict(self) -> dict:
        """A JSON-ready mapping (times rounded to the microsecond)."""
        out = {
            "symbol": self.label,
            "start": round(self.start, 6),
            "end": round(self.end, 6),
        }
        if self.word is not None:
            out["word"] = self.word
        return out
