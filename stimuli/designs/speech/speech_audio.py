"""Speech audio for a VCV token, with its timed segments and acoustic anchors.

``speech_audio("a/b/a", "espeak")`` returns :class:`SpeechAudio`: the samples
(:class:`~stimuli.encode.audio.Audio`, t = 0 at the start of the segments), the timed
segments, and two anchors in seconds:

* **onset**: the consonant's closure onset (the end of the vowel before it);
* **release**: the consonant's release, the start of the vowel after it.

Sources (:data:`SOURCES`; another name is an error listing these):

* ``espeak``: espeak-ng's own voices (default ``en-us``), timed by its phoneme events
  (:func:`visemes.parse.timed_segments` with ``timing="espeak"``);
* ``mbrola``: espeak-ng speaking through an MBROLA diphone voice (default ``mb-us1``); a voice
  that is not installed is the error that says what to install, never a fallback;
* ``recording``: a mono 16-bit WAV and its TextGrid (e.g. from a forced aligner), whose phones
  must be the token's.

**Stops are timed by the acoustics** (:func:`retime_stops`, also used by ``lipstim say``
when it has audio).  Every stop or affricate (``b d g p t k ch j``) between two non-silent,
non-stop segments gets the segment [closure onset, burst), both found in the audio
(:mod:`stimuli.designs.speech.landmarks`): the segment before it ends at the onset, the one after it
starts at the burst.  espeak-ng's events put a voiced stop's end after its burst and
transition (45 ms after it for /aba/) and a voiceless stop's silent closure inside the vowel
before it (41 ms for /apa/), so without this the lips would open well after the sound does.
The segments as the source gave them stay in the record.  For other consonants (or when no
closure is found) the anchors are the segment boundaries, and the record says which.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, replace
from pathlib import Path

from stimuli.designs.speech.landmarks import LandmarkParams, StopLandmarks, find_stop, load_params
from stimuli.encode.audio import Audio, read_wav
from stimuli.encode.files import sha256
from visemes.errors import LipstimError
from visemes.segments import SILENCE, Segment

SOURCES = {
    "espeak": "espeak-ng's own voices (--voice, default en-us)",
    "mbrola": "espeak-ng through an MBROLA voice (--voice, default mb-us1; an opt-in install)",
    "recording": "a recording: TOKEN.wav (mono 16-bit) and TOKEN.TextGrid in --recordings DIR",
}
DEFAULT_VOICES = {"espeak": "en-us", "mbrola": "mb-us1"}
ANCHORS = ("release", "onset")
STOP_KINDS = ("stop", "affricate")


def check_source(source: str, voice: str | None = None) -> str | None:
    """The voice ``source`` will use (its default when ``voice`` is None), after checking
    that the source exists and suits the voice; MBROLA's install is checked here, before any
    work.  Raises a one-line LipstimError otherwise."""
    if source not in SOURCES:
        raise LipstimError(f"unknown audio source '{source}'; valid: {', '.join(SOURCES)}")
    if source == "recording":
        if voice is not None:
            raise LipstimError("--voice applies to espeak and mbrola; a recording has its voice")
        return None
    voice = voice or DEFAULT_VOICES[source]
    is_mbrola = voice.split("/")[-1].startswith("mb-")
    if source == "espeak" and is_mbrola:
        raise LipstimError(
            f"voice '{voice}' is an MBROLA voice; ask for it with --audio mbrola --voice {voice}"
        )
    if source == "mbrola":
        if not is_mbrola:
            raise LipstimError(
                f"voice '{voice}' is not an MBROLA voice; MBROLA voices are named mb-..., "
                "e.g. mb-us1 (or use --audio espeak)"
            )
        from visemes.espeak import check_mbrola

        check_mbrola(voice)
    return voice


def token_name(text: str) -> str:
    """A token's plain name: ``a/b/a`` -> ``aba`` (also the recording's file name)."""
    return "".join(part.strip() for part in text.split("/")) if "/" in text else text.strip()


def recording_files(folder: str | Path, name: str) -> tuple[Path, Path]:
    """``folder/NAME.wav`` and ``folder/NAME.TextGrid``, which must both exist."""
    folder = Path(folder)
    wav, grid = folder / f"{name}.wav", folder / f"{name}.TextGrid"
    missing = [p.name for p in (wav, grid) if not p.is_file()]
    if missing:
        raise LipstimError(
            f"no recording of '{name}' in {folder}: {' and '.join(missing)} missing; give each "
            f"token as NAME.wav (mono 16-bit) with its aligned NAME.TextGrid"
        )
    return wav, grid


@dataclass(frozen=True)
class SpeechAudio:
    """One token's speech.

    Attributes
    ----------
    token : the input (``"a/b/a"``).
    source, voice : where the speech came from (voice None for a recording).
    audio : mono int16 at the source's rate; sample 0 is t = 0 of ``segments``.
    segments : contiguous from 0 to the audio's end (s), stops re-timed (module docstring).
    given_segments : the segments as the source gave them.
    consonant : ``(first, last)`` indices into ``segments`` of the consonant(s) between the
        two vowels.
    onset_s, release_s : the anchors (s from sample 0).
    landmarks : the stop's detected landmarks, or None.
    record : what the sidecar stores about this speech.
    """

    token: str
    source: str
    voice: str | None
    audio: Audio
    segments: list
    given_segments: list
    consonant: tuple[int, int]
    onset_s: float
    release_s: float
    landmarks: StopLandmarks | None
    record: dict

    def timing_record(self) -> dict:
        """What a sidecar records about video timed by this speech: source, voice, the stops
        re-timed, and the engine version or recording files where known."""
        out = {
            "source": self.source,
            "voice": self.voice,
            "retimed_stops": self.record["retimed_stops"],
        }
        for key in ("espeak_version", "wav", "textgrid", "textgrid_sha256"):
            if key in self.record:
                out[key] = self.record[key]
        return out

    def anchor(self, which: str) -> float:
        """``"release"`` or ``"onset"``, in seconds."""
        if which not in ANCHORS:
            raise LipstimError(f"unknown anchor '{which}'; valid: {', '.join(ANCHORS)}")
        return self.release_s if which == "release" else self.onset_s

    @property
    def speech_span(self) -> tuple[float, float]:
        """(start, end) in seconds of the first and last non-silent segments."""
        speech = [s for s in self.segments if s.symbol != SILENCE]
        return speech[0].start, speech[-1].end


def consonant_span(segments: list[Segment], where: str) -> tuple[int, int]:
    """``(first, last)`` indices of the consonants between the two vowels of a V C... V
    token; anything else is an error naming ``where``."""
    from visemes.inventory import load_inventory

    inventory = load_inventory()
    speech = [k for k, s in enumerate(segments) if s.symbol != SILENCE]
    vowel = [inventory[segments[k].symbol].is_vowel for k in speech]
    shape = "".join("V" if v else "C" for v in vowel)
    if len(speech) < 3 or shape != "V" + "C" * (len(speech) - 2) + "V":
        got = " ".join(segments[k].label for k in speech) or "no phonemes"
        raise LipstimError(f"{where}: needs a vowel-consonant-vowel token such as a/b/a, got {got}")
    if speech[-1] - speech[0] != len(speech) - 1:
        raise LipstimError(f"{where}: a silence inside the token; the VCV must be continuous")
    return speech[1], speech[-2]


def _retime(segments: list[Segment], k: int, onset: float, release: float) -> list[Segment]:
    """Segment ``k`` (a stop) set to [onset, release); its neighbours meet it there."""
    out = list(segments)
    out[k - 1] = replace(out[k - 1], end=onset)
    out[k] = replace(out[k], start=onset, end=release)
    out[k + 1] = replace(out[k + 1], start=release)
    return out


def retime_stops(
    segments: list[Segment], audio: Audio, params: LandmarkParams | None = None
) -> tuple[list[Segment], dict[int, StopLandmarks]]:
    """``segments`` with every stop or affricate that stands between two non-silent,
    non-stop segments set to its acoustic [closure onset, burst) in ``audio`` (the
    neighbours end and start there); stops whose closure is not found keep their times.

    Returns the segments and the landmarks found, by segment index (see
    :func:`retimed_record`)."""
    from visemes.inventory import load_inventory

    inventory = load_inventory()
    params = params or load_params()

    def stop(seg):
        return seg.symbol != SILENCE and inventory[seg.symbol].kind in STOP_KINDS

    out, found = list(segments), {}
    for k in range(1, len(out) - 1):
        prev, seg, nxt = out[k - 1], out[k], out[k + 1]
        if not stop(seg) or SILENCE in (prev.symbol, nxt.symbol) or stop(prev) or stop(nxt):
            continue
        landmarks = find_stop(audio.samples, audio.rate, (prev.midpoint, nxt.midpoint), params)
        if landmarks is not None:
            out = _retime(out, k, landmarks.onset_s, landmarks.release_s)
            found[k] = landmarks
    return out, found


def retimed_record(given: list[Segment], found: dict[int, StopLandmarks]) -> list[dict]:
    """One JSON record per re-timed stop: index, symbol, its times as given, landmarks."""
    return [
        {
            "index": k,
            "symbol": given[k].symbol,
            "given": [round(given[k].start, 6), round(given[k].end, 6)],
            "landmarks": lm.as_dict(),
        }
        for k, lm in sorted(found.items())
    ]


def _from_synthesis(token: str, source: str, voice: str, rate: float):
    from visemes.espeak import espeak_version
    from visemes.parse import timed_segments

    timed = timed_segments(token, rate=rate, timing="espeak", voice=voice)
    audio = Audio(timed.audio, int(timed.sample_rate))
    record = {"voice": voice, "espeak_version": espeak_version(), "rate_factor": rate}
    return audio, timed.segments, record


def _from_recording(token: str, wav: Path, textgrid: Path, tier: str | None):
    from visemes.parse import phones_from_input
    from visemes.textgrid import read_textgrid

    audio = read_wav(wav)
    segments = read_textgrid(textgrid, tier=tier)
    want = [p.symbol for p in phones_from_input(token) if p.symbol != SILENCE]
    got = [s.symbol for s in segments if s.symbol != SILENCE]
    if got != want:
        raise LipstimError(
            f"{textgrid}: its phones {' '.join(got) or '(none)'} are not the token {token} "
            f"({' '.join(want)}); is it this recording's TextGrid?"
        )
    if abs(segments[-1].end - audio.duration) > 0.01:
        raise LipstimError(
            f"{textgrid}: it ends at {segments[-1].end:.3f} s but {wav.name} lasts "
            f"{audio.duration:.3f} s; is it this recording's TextGrid?"
        )
    record = {
        "wav": str(wav),
        "wav_sha256": sha256(wav),
        "textgrid": str(textgrid),
        "textgrid_sha256": sha256(textgrid),
        "tier": tier or "phones",
    }
    return audio, segments, record


def speech_audio(
    token: str,
    source: str = "espeak",
    *,
    voice: str | None = None,
    rate: float = 1.0,
    wav: str | Path | None = None,
    textgrid: str | Path | None = None,
    tier: str | None = None,
    params: LandmarkParams | None = None,
) -> SpeechAudio:
    """The speech of ``token`` from ``source``, with its segments and anchors.

    Parameters
    ----------
    token : a VCV token: shorthand (``a/b/a``, ``aba``) or ARPAbet (``AA1 B AA1``).
    source : one of :data:`SOURCES`.
    voice : espeak-ng voice (``espeak``: default en-us; ``mbrola``: default mb-us1).
    rate : speaking-rate factor for espeak/mbrola (a recording keeps its own timing: 1 only).
    wav, textgrid : the recording and its TextGrid (``recording`` only).
    tier : the TextGrid's phone tier (default ``phones``).
    params : landmark-detector parameters (default: the shipped ``landmarks`` table).
    """
    voice = check_source(source, voice)
    if source == "recording":
        if wav is None or textgrid is None:
            raise LipstimError("a recording needs its WAV and its TextGrid (--recordings DIR)")
        if rate != 1.0:
            raise LipstimError(
                f"--rate {rate:g} with a recording: a recording keeps its own timing"
            )
        audio, given, record = _from_recording(token, Path(wav), Path(textgrid), tier)
    else:
        if wav is not None or textgrid is not None:
            raise LipstimError(f"a WAV and a TextGrid are for --audio recording, not {source}")
        audio, given, record = _from_synthesis(token, source, voice, rate)
    first, last = consonant_span(given, f"token {token}")
    params = params or load_params()
    segments, found = retime_stops(given, audio, params)
    landmarks = found.get(first) if first == last else None
    if landmarks is not None:
        onset, release = landmarks.onset_s, landmarks.release_s
        method = "acoustic: closure onset and burst (stimuli/designs/speech/landmarks.py)"
    else:
        onset, release = segments[first].start, segments[last].end
        method = "segment boundaries (no stop closure to detect)"
    record = {
        "source": source,
        "token": token,
        **record,
        "sample_rate_hz": audio.rate,
        "samples": len(audio.samples),
        "samples_sha256": hashlib.sha256(audio.samples.tobytes()).hexdigest(),
        "anchors": {
            "onset_s": round(onset, 9),
            "release_s": round(release, 9),
            "method": method,
            "landmarks": landmarks.as_dict() if landmarks else None,
            "detector": params.as_dict() if landmarks else None,
        },
        "retimed": landmarks is not None,
        "retimed_stops": retimed_record(given, found),
        "given_segments": [s.as_dict() for s in given],
    }
    return SpeechAudio(
        token, source, voice, audio, segments, list(given), (first, last), onset, release,
        landmarks, record,
    )  # fmt: skip


@dataclass(frozen=True)
class AudioSource:
    """Where a set's speech comes from: a source name, its voice, and for recordings the
    folder holding ``TOKEN.wav`` + ``TOKEN.TextGrid``.  Build it with :func:`audio_source`."""

    name: str
    voice: str | None = None
    recordings: Path | None = None
    tier: str | None = None
    params: LandmarkParams | None = None

    def speech(self, token: str, rate: float = 1.0) -> SpeechAudio:
        """The :class:`SpeechAudio` of ``token`` (``a/b/a``) from this source."""
        wav = grid = None
        if self.name == "recording":
            wav, grid = recording_files(self.recordings, token_name(token))
        return speech_audio(
            token, self.name, voice=self.voice, rate=rate, wav=wav, textgrid=grid,
            tier=self.tier, params=self.params,
        )  # fmt: skip

    def describe(self) -> dict:
        out = {"source": self.name, "voice": self.voice}
        if self.recordings is not None:
            out["recordings"] = str(self.recordings)
        return out


def audio_source(
    name: str,
    voice: str | None = None,
    recordings: str | Path | None = None,
    tier: str | None = None,
    landmarks: str | Path = "landmarks",
) -> AudioSource:
    """A checked :class:`AudioSource` (unknown source, unsuitable voice, a missing MBROLA
    voice or recordings folder: one-line errors, before anything renders)."""
    voice = check_source(name, voice)
    if name == "recording":
        if recordings is None:
            raise LipstimError(
                "--audio recording needs --recordings DIR (TOKEN.wav + TOKEN.TextGrid)"
            )
        if not Path(recordings).is_dir():
            raise LipstimError(f"--recordings {recordings}: no such folder")
    elif recordings is not None:
        raise LipstimError(f"--recordings is for --audio recording, not {name}")
    path = Path(recordings) if recordings is not None else None
    return AudioSource(name, voice, path, tier, load_params(landmarks))
