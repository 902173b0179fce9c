"""The timed phoneme segment: the one type every timing source produces."""

from __future__ import annotations

from dataclasses import dataclass

SILENCE = "sil"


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
