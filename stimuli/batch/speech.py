"""Speech audio and McGurk pairs in batch designs.

**Speech.**  ``audio = "espeak"`` (or ``"mbrola"``, or ``"recording"`` with ``recordings =
"DIR"``) makes each stimulus's audio from its token's own speech, and times the token by
it, as ``lipstim vcv --audio`` does (:mod:`stimuli.designs.pipeline.spoken`); ``voice`` picks the
voice (defaults: ``en-us``, ``mb-us1``).  ``audio_offset_ms`` shifts that speech against the
video as it shifts a WAV.  The source is checked when the design is read (an MBROLA voice
that is not installed, a missing recording, a TextGrid whose phones are not the token's, a
token that is not vowel-consonant-vowel), with errors that cite the file and key.

**McGurk pairs.**  ``visual_consonant`` and ``audio_consonant`` (factors or settings; both,
instead of ``consonant``) make each stimulus the visual token's video with the audio token's
speech, aligned at the release (``align = "onset"``: at the closure onset) plus
``audio_offset_ms``, as ``lipstim mcgurk`` does (:mod:`stimuli.designs.sets.mcgurk`).  The vowel
context is each stimulus's ``vowel`` (``a/g/a`` with ``a/b/a``).  ``visual_timing`` is
``source`` (the visual token timed by its own speech, the default) or ``default``.  A pair
needs a speech source: ``audio = "espeak"``, ``"mbrola"`` or ``"recording"``.  Every
placement is checked when the design is read: an offset that would cut the speech is an
error giving the ``lead_in_ms`` (or ``lead_out_ms``) that makes room.  Its id starts with
``V-aga_A-aba`` (the placeholder ``{mcgurk}``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from stimuli.batch.recipes import McGurk, Speech, Spoken, engine_record
from visemes.datafiles import DataTable
from visemes.errors import LipstimError

SPEECH_KEYS = ("voice", "recordings")
PAIR_KEYS = ("visual_consonant", "audio_consonant")
MCGURK_KEYS = (*PAIR_KEYS, "align", "visual_timing")


def is_source(audio: Any) -> bool:
    """Whether an ``audio`` value names a speech source rather than a WAV file."""
    from stimuli.designs.speech.speech_audio import SOURCES

    return isinstance(audio, str) and audio in SOURCES


def where_of(key: str, factors: Mapping, fixed: Mapping, value: Any = None) -> str:
    """The design key that gave ``key`` its value: ``factors.KEY[i]`` or ``settings.KEY``."""
    if key in factors:
        levels = factors[key]
        return f"factors.{key}[{levels.index(value)}]" if value in levels else f"factors.{key}"
    return f"settings.{key}"


class _Remembered:
    """An :class:`~stimuli.designs.speech.speech_audio.AudioSource` that makes each token's speech
    once (per rate): checking a design's placements needs the same few tokens again and
    again."""

    def __init__(self, source):
        self.source, self.made = source, {}
        self.name = source.name

    def speech(self, token: str, rate: float = 1.0):
        if (token, rate) not in self.made:
            self.made[token, rate] = self.source.speech(token, rate=rate)
        return self.made[token, rate]


@dataclass
class SpeechReader:
    """Checks a design's speech and McGurk keys and makes each row's recipe, caching what
    it synthesises (the same token, source and rate is made once)."""

    table: DataTable
    factors: dict
    fixed: dict
    sources: dict = field(default_factory=dict)
    made: dict = field(default_factory=dict)
    remembered: dict = field(default_factory=dict)  # Speech -> _Remembered source

    def has(self, key: str) -> bool:
        return key in self.factors or key in self.fixed

    @property
    def mcgurk(self) -> bool:
        return any(self.has(k) for k in PAIR_KEYS)

    def check_keys(self, continuum: bool) -> None:
        """Contradictions between the keys, before any row is made."""
        t = self.table
        audio_levels = self.factors.get("audio", [self.fixed.get("audio")])
        speech = [a for a in audio_levels if is_source(a)]
        if self.mcgurk:
            for k in PAIR_KEYS:
                if not self.has(k):
                    raise t.error(
                        "factors", f"a McGurk design needs both {' and '.join(PAIR_KEYS)}; add {k}"
                    )
            for k in ("consonant", "text"):
                if self.has(k):
                    raise t.error(
                        where_of(k, self.factors, self.fixed),
                        "a McGurk design's tokens are visual_consonant and audio_consonant; "
                        f"remove {k}",
                    )
            if len(speech) != len(audio_levels):
                raise t.error(
                    where_of("audio", self.factors, self.fixed),
                    ("" if self.has("audio") else "missing: ")
                    + 'a McGurk pair needs speech with its timing: audio = "espeak", "mbrola" '
                    'or "recording" (a WAV file has no phoneme times to align)',
                )
        else:
            for k in MCGURK_KEYS[2:]:
                if self.has(k):
                    raise t.error(
                        where_of(k, self.factors, self.fixed),
                        f"{k} is for McGurk pairs: add visual_consonant and audio_consonant",
                    )
        if speech and continuum:
            raise t.error(
                where_of("audio", self.factors, self.fixed, speech[0]),
                "continuum steps are made in track space and have no speech of their own; "
                "give a WAV file as audio, or no audio",
            )
        for k in SPEECH_KEYS:
            if self.has(k) and not speech:
                raise t.error(
                    where_of(k, self.factors, self.fixed),
                    f'{k} is for speech audio: write audio = "espeak", "mbrola" or "recording"',
                )
        if self.has("recordings") and "recording" not in speech:
            raise t.error(
                where_of("recordings", self.factors, self.fixed),
                'recordings needs audio = "recording"',
            )

    def speech(self, values: Mapping[str, Any]) -> Speech:
        """The checked :class:`~stimuli.batch.recipes.Speech` of a row."""
        from stimuli.designs.speech.speech_audio import check_source

        source, voice = values["audio"], values.get("voice")
        recordings = values.get("recordings") if source == "recording" else None
        key = (source, voice, recordings)
        if key not in self.sources:
            if source == "recording" and recordings is None:
                raise self.table.error(
                    where_of("audio", self.factors, self.fixed, source),
                    'audio = "recording" needs recordings = "DIR" (TOKEN.wav and '
                    "TOKEN.TextGrid, relative to the design file)",
                )
            where = where_of("voice" if voice else "audio", self.factors, self.fixed,
                             voice or source)  # fmt: skip
            try:
                used = check_source(source, voice if source != "recording" else None)
                engine = engine_record(source, used)
            except LipstimError as exc:
                raise self.table.error(where, str(exc)) from None
            self.sources[key] = Speech(source, used, recordings, tuple(sorted(engine.items())))
        return self.sources[key]

    def source(self, speech: Speech) -> _Remembered:
        if speech not in self.remembered:
            self.remembered[speech] = _Remembered(speech.audio_source())
        return self.remembered[speech]

    def _try(self, where: str, sid: str | None, func, *args):
        try:
            return func(*args)
        except LipstimError as exc:  # the library names command-line options; these are keys
            text = str(exc).replace("--lead-in-ms ", "lead_in_ms = ")
            text = text.replace("--lead-out-ms ", "lead_out_ms = ")
            raise self.table.error(where, f"for {sid}: {text}" if sid else text) from None

    def spoken(self, text: str, values: Mapping, settings, sid: str) -> Spoken:
        """The row's :class:`~stimuli.batch.recipes.Spoken`; its speech is made (or read)
        here, once per token, source and rate, so a bad token or recording fails now."""
        speech = self.speech(values)
        where = where_of("audio", self.factors, self.fixed, values["audio"])
        key = ("spoken", text, speech, settings.rate)
        if key not in self.made:
            if speech.source == "recording" and settings.rate != 1.0:
                raise self.table.error(
                    where_of("rate", self.factors, self.fixed, values.get("rate")),
                    f"for {sid}: a recording keeps its own timing; remove rate (or set it to 1)",
                )
            self.made[key] = self._try(where, sid, self.source(speech).speech, text, settings.rate)
        return Spoken(text, speech)

    def pair(self, values: Mapping, settings, sid: str) -> McGurk:
        """The row's :class:`~stimuli.batch.recipes.McGurk`; its placement is checked here
        (speech made once per token, source and rate)."""
        from stimuli.designs.sets.mcgurk import plan_mcgurk, prepare_mcgurk

        speech = self.speech(values)
        vowel = values.get("vowel", "a")
        offset = values.get("audio_offset_ms", 0.0)
        where_off = where_of("audio_offset_ms", self.factors, self.fixed, offset)
        where = where_off if self.has("audio_offset_ms") else "factors"
        (pair,) = self._try(
            where, sid, plan_mcgurk, [values["visual_consonant"]], [values["audio_consonant"]],
            ".", f"{vowel}_{vowel}", [offset], False, values.get("align", "release"),
        )  # fmt: skip
        timing = values.get("visual_timing", "source")
        recipe = McGurk(pair, speech, timing)
        s = settings
        key = ("mcgurk", recipe, s.fps, s.method, s.rate, s.lead_in_ms, s.lead_out_ms)
        if key not in self.made:
            if not self.has("audio_offset_ms"):
                where = where_of("audio", self.factors, self.fixed, values["audio"])
            named = replace(pair, out=Path(f"{sid}.mp4"))  # its errors start with the id
            source = self.source(speech)
            prepared = self._try(where, None, prepare_mcgurk, [named], settings, source, timing)
            self.made[key] = prepared.placements[0].record()
        return recipe


def pair_name(values: Mapping[str, Any]) -> tuple[str, str]:
    """(``V-aga_A-aba``, ``visual a/g/a, audio a/b/a``): a McGurk row's name, as ``lipstim
    mcgurk`` names it without the offset, and its input label."""
    from stimuli.designs.speech.speech_audio import token_name

    vowel = values.get("vowel", "a")
    visual = f"{vowel}/{values['visual_consonant']}/{vowel}"
    audio = f"{vowel}/{values['audio_consonant']}/{vowel}"
    return f"V-{token_name(visual)}_A-{token_name(audio)}", f"visual {visual}, audio {audio}"
