"""Stimuli timed by their own speech: the tracks follow segments that came with audio
(espeak-ng's synthesis, a recording and its TextGrid) and that audio is muxed unshifted, so
the lips and the sound agree.

The sidecar gets, besides what :func:`~stimuli.designs.pipeline.stimulus.render_stimulus` writes:

* ``timing``: where the segments came from (``source`` espeak / mbrola / textgrid /
  segments / recording, the voice and espeak-ng version, files and their sha256);
* ``audio.source``: the audio's source instead of ``"samples"``, and ``audio.speech``: the
  :class:`~stimuli.designs.speech.speech_audio.SpeechAudio` record (anchors, detector, the segments
  as the source gave them) when there is one.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

from coarticulation.blending import make_tracks
from stimuli.designs.pipeline.sidecar import update_sidecar
from stimuli.designs.pipeline.stimulus import Settings, render_stimulus
from stimuli.encode.audio import Audio


def render_timed(
    label: str,
    segments: list,
    out: str | Path,
    settings: Settings,
    *,
    timing: dict,
    audio: Audio | str | Path | None = None,
    audio_record: dict | None = None,
    face=None,
    progress: Callable[[int, int], None] | None = None,
) -> dict:
    """Render ``segments`` (tracks by ``settings.method`` at ``settings.fps``) with ``audio``
    placed at their t = 0 (plus ``settings.audio_offset_ms`` and the lead-in); returns the
    sidecar.

    Parameters
    ----------
    label : what the sidecar's ``input`` says (``"a/b/a"``, the text).
    segments : list of Segment, contiguous from 0 (s).
    timing : the sidecar's ``timing`` record.
    audio : the speech (None: ``settings.audio``, if any).
    audio_record : merged into the sidecar's ``audio`` record.
    """
    tracks = make_tracks(segments, fps=settings.fps, method=settings.method)
    s = replace(settings, audio=audio) if audio is not None else settings
    render_stimulus(tracks, out, s, face=face, progress=progress, input_label=label)
    changes = {"timing": timing}
    if audio_record and s.audio is not None:
        changes["audio"] = audio_record
    return update_sidecar(Path(out).with_suffix(".json"), changes)


def render_spoken(
    text: str,
    out: str | Path,
    settings: Settings,
    speech,
    face=None,
    progress: Callable[[int, int], None] | None = None,
) -> dict:
    """Render ``text`` timed by its :class:`~stimuli.designs.speech.speech_audio.SpeechAudio`
    ``speech``, with that speech as the audio; returns the sidecar."""
    return render_timed(
        text, speech.segments, out, settings, timing=speech.timing_record(), audio=speech.audio,
        audio_record={"source": speech.source, "speech": speech.record}, face=face,
        progress=progress,
    )  # fmt: skip
