"""Stimuli that are more than an input text: continuum steps, tokens timed by their own
speech, McGurk pairs.

A **recipe** is small, picklable data made when the design is read
(:mod:`stimuli.batch.continua`, :mod:`stimuli.batch.speech`) and carried by the stimulus's
task to a worker, which calls :meth:`render`.  Each recipe renders through the code of the
command that makes the same stimulus alone, so a batch stimulus is that command's stimulus:

* :class:`ContinuumStep`: :func:`stimuli.designs.sets.continuum.render_step` (as ``lipstim
  continuum``), with the step's tracks, its sidecar's ``continuum`` and ``design`` records;
* :class:`Spoken`: :func:`stimuli.designs.pipeline.spoken.render_spoken` (as ``lipstim vcv --audio``):
  the token is timed by its own speech, stops re-timed to the audio's closure and burst,
  and that speech is the audio, placed at ``audio_offset_ms``;
* :class:`McGurk`: :func:`stimuli.designs.sets.mcgurk.prepare_mcgurk` and
  :func:`~stimuli.designs.sets.mcgurk.render_pair` (as ``lipstim mcgurk``): the visual token's
  video with the audio token's speech, anchor on anchor, plus the offset;
* :class:`TracksFile`: a tracks file's tracks, as ``lipstim render TRACKS``;
* :class:`Timed`: an input with its own timing (espeak-ng's, a TextGrid's, a segment
  list's) and the speech it came with, as ``lipstim say --timing espeak`` or ``--textgrid``.

:meth:`record` is what the input hash covers (with the sha256 of :meth:`input_files`);
:meth:`render` and :meth:`audio` return the audio before placement
(:class:`~stimuli.encode.audio.Audio`, None where the stimulus's settings give it), which
the worker places again for each degraded version, sample for sample.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache
from importlib import resources
from pathlib import Path

from visemes.errors import LipstimError


@lru_cache(maxsize=1)
def landmarks_table_sha256() -> str:
    """sha256 of the shipped landmarks table (its parameters re-time every stop)."""
    import hashlib

    data = resources.files("stimuli.designs").joinpath("data", "landmarks.toml").read_bytes()
    return hashlib.sha256(data).hexdigest()


def engine_record(source: str, voice: str | None) -> dict:
    """What made synthesised speech: espeak-ng's version and, for MBROLA, the sha256 of the
    voice's data file (``{}`` for a recording: its files' sha256 are hashed instead)."""
    if source == "recording":
        return {}
    from stimuli.batch.sources import file_sha256
    from visemes.espeak import espeak_version, mbrola_voice_paths

    out = {"espeak_version": espeak_version()}
    if source == "mbrola":
        _, paths = mbrola_voice_paths(voice)
        out["voice_data_sha256"] = file_sha256(paths[0])
    return out


@dataclass(frozen=True)
class Speech:
    """A checked speech source: ``source`` (espeak, mbrola, recording), the ``voice`` used
    (its default filled in; None for a recording), the ``recordings`` folder (absolute), and
    ``engine`` (:func:`engine_record`'s items, as found where the design was read)."""

    source: str
    voice: str | None
    recordings: str | None
    engine: tuple  # sorted (key, value) pairs of engine_record(), hashable

    def audio_source(self):
        """The :class:`~stimuli.designs.speech.speech_audio.AudioSource` (checked again here)."""
        from stimuli.designs.speech.speech_audio import audio_source

        return audio_source(self.source, self.voice, self.recordings)

    def files(self, tokens) -> tuple[str, ...]:
        """The recording's ``TOKEN.wav`` and ``TOKEN.TextGrid`` of each token (``()`` for
        synthesis); an error if one is missing."""
        if self.source != "recording":
            return ()
        from stimuli.designs.speech.speech_audio import recording_files, token_name

        out = []
        for token in tokens:
            out += [str(p) for p in recording_files(self.recordings, token_name(token))]
        return tuple(out)

    def record(self) -> dict:
        out = {"source": self.source, "voice": self.voice, **dict(self.engine)}
        if self.recordings is not None:
            out["recordings"] = self.recordings
        out["landmarks_sha256"] = landmarks_table_sha256()
        return out

    def check(self, host: str) -> None:
        """The worker must synthesise with what the client hashed."""
        if self.source == "recording":
            return
        found = engine_record(self.source, self.voice)
        if found != dict(self.engine):
            raise LipstimError(
                f"worker {host} has other speech synthesis than the client ({found} here, "
                f"{dict(self.engine)} there); install the same espeak-ng (and MBROLA voice) on "
                "every worker"
            )


def speech_of(source) -> Speech:
    """The :class:`Speech` of a command's checked
    :class:`~stimuli.designs.speech.speech_audio.AudioSource` (its engine recorded now)."""
    recordings = str(source.recordings) if source.recordings is not None else None
    engine = engine_record(source.name, source.voice)
    return Speech(source.name, source.voice, recordings, tuple(sorted(engine.items())))


@dataclass(frozen=True)
class ContinuumStep:
    """One step of a planned continuum (:class:`stimuli.designs.sets.continuum.Continuum`)."""

    plan: object  # Continuum
    step: object  # Step

    kind = "continuum"

    @property
    def label(self) -> str:
        """``continuum a/b/a -> a/d/a alpha 0.5`` (with ``, NAME=VALUE`` per sweep)."""
        plan, step = self.plan, self.step
        head = plan.text(plan.first)
        if plan.second is not None:
            head += f" -> {plan.text(plan.second)} alpha {step.alpha:g}"
        return "continuum " + ", ".join([head, *(f"{s.name}={v:g}" for s, v in step.sweeps)])

    def record(self) -> dict:
        plan, step = self.plan, self.step
        return {
            "kind": self.kind,
            "set": plan.stem,
            "step": step.name,
            "context": plan.context.spelled,
            "first": plan.text(plan.first),
            "second": plan.text(plan.second) if plan.second is not None else None,
            "axes": [ax.record() for ax in plan.axes],  # spacing, positions (alphas), values
            "index": list(step.index),
            "alpha": step.alpha,
            "sweeps": {s.name: v for s, v in step.sweeps},
        }

    def input_files(self) -> tuple[str, ...]:
        return ()

    def check(self, host: str) -> None:
        return None

    def render(self, out: Path, settings, face, progress=None):
        from stimuli.designs.sets.continuum import render_step

        render_step(self.plan, self.step, out, settings, face, progress)
        return None  # any audio is the settings' WAV

    def audio(self, settings):
        return None


@dataclass(frozen=True)
class Spoken:
    """A VCV token (``a/b/a``) timed by its own speech, which is its audio."""

    token: str
    speech: Speech

    kind = "spoken"

    def record(self) -> dict:
        return {"kind": self.kind, "token": self.token, "speech": self.speech.record()}

    def input_files(self) -> tuple[str, ...]:
        return self.speech.files([self.token])

    def check(self, host: str) -> None:
        self.speech.check(host)

    def _speech(self, settings):
        return self.speech.audio_source().speech(self.token, rate=settings.rate)

    def render(self, out: Path, settings, face, progress=None):
        from stimuli.designs.pipeline.spoken import render_spoken

        speech = self._speech(settings)
        render_spoken(self.token, out, settings, speech, face=face, progress=progress)
        return speech.audio

    def audio(self, settings):
        return self._speech(settings).audio


@dataclass(frozen=True)
class McGurk:
    """A McGurk pair (:class:`stimuli.designs.sets.mcgurk.Pair`, its ``out`` set per render) with
    its speech source and the visual token's timing (``source`` or ``default``)."""

    pair: object  # Pair
    speech: Speech
    visual_timing: str

    kind = "mcgurk"

    def record(self) -> dict:
        p = self.pair
        return {
            "kind": self.kind,
            "visual": p.visual,
            "audio": p.audio,
            "offset_ms": p.offset_ms,
            "align": p.align,
            "visual_timing": self.visual_timing,
            "speech": self.speech.record(),
        }

    def input_files(self) -> tuple[str, ...]:
        return self.speech.files(dict.fromkeys([self.pair.visual, self.pair.audio]))

    def check(self, host: str) -> None:
        self.speech.check(host)

    def prepare(self, out: Path, settings):
        """(the pair named by ``out``, its :class:`~stimuli.designs.sets.mcgurk.Prepared`)."""
        from stimuli.designs.sets.mcgurk import prepare_mcgurk

        pair = replace(self.pair, out=Path(out))
        source = self.speech.audio_source()
        return pair, source, prepare_mcgurk([pair], settings, source, self.visual_timing)

    def render(self, out: Path, settings, face, progress=None):
        from stimuli.designs.sets.mcgurk import render_pair

        pair, source, prepared = self.prepare(out, settings)
        render_pair(pair, 0, prepared, settings, source, face, progress)
        return prepared.placements[0].audio

    def audio(self, settings):
        return self.prepare(Path("x.mp4"), settings)[2].placements[0].audio


@dataclass(frozen=True)
class TracksFile:
    """A tracks file's :class:`~coarticulation.tracks.Tracks` (``lipstim render TRACKS``),
    with the phonemes it was given; ``label`` is the sidecar's input."""

    tracks: object  # Tracks
    label: str

    kind = "tracks"

    def record(self) -> dict:
        from stimuli.batch.key import tracks_digest

        return {"kind": self.kind, "label": self.label, "tracks": tracks_digest(self.tracks)}

    def input_files(self) -> tuple[str, ...]:
        return ()

    def check(self, host: str) -> None:
        return None

    def render(self, out: Path, settings, face, progress=None):
        from stimuli.designs.pipeline.stimulus import render_stimulus

        render_stimulus(self.tracks, out, settings, face=face, progress=progress,
                        input_label=self.label)  # fmt: skip
        return None  # any audio is the settings' WAV

    def audio(self, settings):
        return None


@dataclass(frozen=True)
class Timed:
    """An input timed by segments that came with it (``lipstim say`` with ``--timing
    espeak``, ``--textgrid`` or ``--segments``): the segments (s), the sidecar's ``input``
    label and ``timing`` record, and the speech they came with (an
    :class:`~stimuli.encode.audio.Audio`, or None) with its sidecar ``audio`` record."""

    label: str
    segments: tuple
    timing: dict
    sound: object = None  # Audio (not "speech": that names a checked source)
    audio_record: dict | None = None

    kind = "timed"

    def record(self) -> dict:
        import dataclasses

        from stimuli.batch.key import audio_digest

        return {
            "kind": self.kind,
            "label": self.label,
            "segments": [dataclasses.asdict(seg) for seg in self.segments],
            "timing": self.timing,
            "speech": audio_digest(self.sound),
            "audio_record": self.audio_record,
        }

    def input_files(self) -> tuple[str, ...]:
        return ()

    def check(self, host: str) -> None:
        return None

    def render(self, out: Path, settings, face, progress=None):
        from stimuli.designs.pipeline.spoken import render_timed

        render_timed(
            self.label, list(self.segments), out, settings, timing=self.timing,
            audio=self.sound, audio_record=self.audio_record, face=face, progress=progress,
        )  # fmt: skip
        return self.sound

    def audio(self, settings):
        return self.sound
