"""One entry point: any supported input -> timed segments (and audio, when espeak-ng speaks).

How an input string is read (``notation="auto"``; ``docs/inputs.md`` has examples):

1. it contains ``{`` -> **text** with inline phonemes;
2. it contains an IPA letter or mark (``ˈ ˌ ː ə ʃ æ ð ...``), or is wrapped in ``/.../`` ->
   **IPA**;
3. it contains ``/`` -> **VCV shorthand** (``a/b/a``, ``i/th/i``);
4. it is upper case and every token looks like an ARPAbet symbol (one or two letters and an
   optional stress digit), with at least one digit or all tokens real symbols -> **ARPAbet**
   (``AA1 B AA1``; ``AA1 QQ`` is ARPAbet with an error at QQ);
5. it is one lower-case token of the form vowel-consonant-vowel with the same vowel ``a``,
   ``i`` or ``u`` on both sides and a shorthand consonant between (``aba``, ``atha``,
   ``ishi``) -> **VCV shorthand**: such a token is never looked up (CMUdict reads "aba" as
   an acronym);
6. anything else -> **text**, through CMUdict (``--g2p espeak`` for espeak-ng's rules).

``notation=`` (``--notation`` on the command line) forces one reading.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from visemes.durations import lead_silence, time_phones
from visemes.errors import LipstimError
from visemes.labels import is_silence_label
from visemes.notation import from_ipa, ipa_letters, is_arpabet_token, parse_arpabet
from visemes.segments import Phone, Segment
from visemes.shorthand import parse_shorthand, shorthand_table

NOTATIONS = ("auto", "shorthand", "arpabet", "ipa", "text")
TIMINGS = ("default", "espeak")
_ARPABET_SHAPE = r"^[A-Z]{1,2}[0-9]?$"
_BARE_VCV_VOWELS = ("a", "i", "u")

__all__ = [
    "NOTATIONS",
    "TIMINGS",
    "Timed",
    "detect_notation",
    "parse_arpabet",
    "phones_from_input",
    "segments_from_input",
    "timed_segments",
]


def is_bare_vcv(text: str) -> bool:
    """True for ``aba``, ``atha``, ``ishi``: same vowel (a, i or u) around one shorthand
    consonant, lower case, no slashes."""
    if len(text) < 3 or text != text.lower() or text[0] not in _BARE_VCV_VOWELS:
        return False
    if text[-1] != text[0]:
        return False
    table = shorthand_table()
    middle = text[1:-1]
    return middle in table and middle not in ("a", "e", "i", "o", "u")


def detect_notation(text: str) -> str:
    """Which notation ``text`` is written in (rules in the module docstring)."""
    s = text.strip()
    if not s:
        raise LipstimError("empty input; write for example a/b/a, 'AA1 B AA1' or some words")
    if "{" in s:
        return "text"
    if any(c in ipa_letters() for c in s) or (
        len(s) > 2 and s[0] == "/" and s[-1] == "/" and "/" not in s[1:-1]
    ):
        return "ipa"
    if "/" in s:
        return "shorthand"
    tokens = s.split()
    if s == s.upper() and all(re.match(_ARPABET_SHAPE, t) for t in tokens):
        if any(t[-1].isdigit() for t in tokens) or all(is_arpabet_token(t) for t in tokens):
            return "arpabet"
    if is_bare_vcv(s):
        return "shorthand"
    return "text"


def phones_from_input(
    text: str, g2p: str = "cmudict", notation: str = "auto", voice: str = "en-us"
) -> list[Phone]:
    """The phonemes of an input string, untimed.

    Parameters
    ----------
    text : str
        Shorthand, ARPAbet, IPA or text (see the module docstring).
    g2p : str
        For text: ``"cmudict"`` or ``"espeak"``.
    notation : str
        One of :data:`NOTATIONS`.
    voice : str
        espeak-ng voice for ``g2p="espeak"``.
    """
    if notation not in NOTATIONS:
        raise LipstimError(f"unknown notation '{notation}'; valid: {', '.join(NOTATIONS)}")
    kind = detect_notation(text) if notation == "auto" else notation
    s = text.strip()
    if notation == "auto" and all(is_silence_label(t) for t in s.split()):
        raise LipstimError(
            f"'{s}' is a silence label, not speech (as text it would be read as a word); "
            "for a face at rest add --lead-in-ms to a stimulus, or write the word inline, "
            f"e.g. {s}{{S IH1 L}}"
        )
    if kind == "shorthand":
        return [Phone(sym, st) for sym, st in parse_shorthand(s)]
    if kind == "arpabet":
        return [Phone(sym, st) for sym, st in parse_arpabet(s)]
    if kind == "ipa":
        out = []
        for k, chunk in enumerate(s.strip("/").split()):
            out += [Phone(sym, st, None, None, k) for sym, st in from_ipa(chunk)]
        return out
    from visemes.text import phones_from_text

    return phones_from_text(s, g2p=g2p, espeak_voice=voice)


def segments_from_input(
    text: str, rate: float = 1.0, g2p: str = "cmudict", notation: str = "auto"
) -> list[Segment]:
    """Timed segments of an input string through the default duration model.

    ``segments_from_input("a/b/a")``, ``("AA1 B AA1")``, ``("speech")``,
    ``("ˈspiːtʃ")`` all work; see the module docstring for how they are told apart.
    """
    return time_phones(phones_from_input(text, g2p=g2p, notation=notation), rate=rate)


@dataclass(frozen=True)
class Timed:
    """Segments from any timing source, with audio when the source made some.

    Attributes
    ----------
    segments : list of Segment
    audio : numpy.ndarray or None
        int16 mono speech (``timing="espeak"``), else None.
    sample_rate : int or None
        Hz.
    source : str
        ``default``, ``espeak``, ``textgrid`` or ``segments``.
    """

    segments: list
    audio: object = None
    sample_rate: int | None = None
    source: str = "default"


def timed_segments(
    text: str | None = None,
    *,
    rate: float = 1.0,
    g2p: str = "cmudict",
    notation: str = "auto",
    timing: str = "default",
    voice: str = "en-us",
    textgrid: str | Path | None = None,
    tier: str | None = None,
    word_tier: str | None = None,
    spn: str = "error",
    segments_file: str | Path | None = None,
) -> Timed:
    """Timed segments from whichever source is given: ``text`` (timed by the default model or
    by espeak-ng), a TextGrid, or a segment list (CSV/JSON).  Exactly one source."""
    given = [
        n
        for n, v in (("INPUT", text), ("--textgrid", textgrid), ("--segments", segments_file))
        if v is not None
    ]
    if len(given) != 1:
        raise LipstimError(
            "give exactly one of INPUT, --textgrid FILE or --segments FILE"
            + (f" (got {', '.join(given)})" if given else "")
        )
    if timing not in TIMINGS:
        raise LipstimError(f"unknown --timing '{timing}'; valid: {', '.join(TIMINGS)}")
    if textgrid is not None:
        from visemes.textgrid import read_textgrid

        return Timed(
            read_textgrid(textgrid, tier=tier, word_tier=word_tier, spn=spn), source="textgrid"
        )
    if segments_file is not None:
        from visemes.segment_files import read_segments

        return Timed(read_segments(segments_file), source="segments")
    phones = phones_from_input(text, g2p=g2p, notation=notation, voice=voice)
    if timing == "default":
        return Timed(time_phones(phones, rate=rate))
    from visemes.espeak import synthesize

    lead_in, lead_out = lead_silence()
    syn = synthesize(phones, rate=rate, voice=voice, lead_in=lead_in, lead_out=lead_out)
    return Timed(syn.segments, syn.audio, syn.sample_rate, source="espeak")
