"""Reading folders written by the previous version's set commands, so they are not rendered again.

Before one runner rendered every command, ``lipstim vcv``, ``lipstim continuum`` and
``lipstim mcgurk`` kept no finished markers: each sidecar carried
``"resume": {"format": "lipstim-resume/1", "key", "covers"}``, the sha256 of a canonical JSON
(sorted keys, compact separators) of the token's input, design record, settings record, face
(name, a fingerprint of its geometry, colours, landmarks and rig, and its table), speech and
the software versions.  :func:`adopt` keeps such a stimulus when the key its sidecar records
is the key that version computes for this run's stimulus (:func:`vcv_key`, :func:`step_key`,
:func:`pair_key`, exactly as it computed them) and every file its sidecar lists still has
its recorded sha256: the stimulus gets a finished marker with this version's render key and is
not rendered.  Anything else renders it again, as a new stimulus would be.
"""

from __future__ import annotations

import hashlib
import json
from functools import lru_cache

from stimuli.batch.folder import BatchFolder
from stimuli.batch.key import audio_digest, tracks_digest
from stimuli.batch.spec import StimulusSpec
from stimuli.encode.files import sha256
from visemes.errors import LipstimError

FORMAT = "lipstim-resume/1"


def adopt(folder: BatchFolder, spec: StimulusSpec, key: str) -> bool:
    """Give ``spec`` a finished marker with ``key`` if the previous version finished it in
    ``folder`` with the key it would compute now (``spec.legacy()``); True if it did."""
    if spec.legacy is None or folder.read_marker(spec.id) is not None:
        return False
    try:
        path = folder.target(f"{spec.stem}.json")
        sidecar = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, LipstimError):
        return False
    resume = sidecar.get("resume") if isinstance(sidecar, dict) else None
    if not isinstance(resume, dict) or resume.get("format") != FORMAT:
        return False
    digests = sidecar.get("sha256")
    if not isinstance(digests, dict) or not digests:
        return False
    for name, digest in digests.items():
        file = path.parent / name
        if not file.is_file() or sha256(file) != digest:
            return False
    if resume.get("key") != spec.legacy():
        return False
    folder.adopt(spec.id, spec.stem, key, {"text": spec.text, "levels": {}, "adopted": FORMAT})
    return True


# --- the previous version's key, as it computed it -------------------------------------------


def _key(parts: dict) -> str:
    text = json.dumps(parts, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def face_fingerprint(face) -> str:
    """sha256 (hex) of a face's name, origin, rig record, landmarks and every part's vertices,
    triangles, colours, material and lip weights (float64 / int64 bytes, in name order)."""
    import numpy as np

    h = hashlib.sha256()
    h.update(json.dumps([face.name, face.origin], sort_keys=True).encode())
    h.update(json.dumps(face.rig, sort_keys=True, default=str).encode())
    for name in sorted(face.landmarks):
        h.update(name.encode())
        h.update(np.ascontiguousarray(face.landmarks[name], dtype=np.float64).tobytes())
    for name in sorted(face.parts):
        part = face.parts[name]
        h.update(name.encode())
        h.update(np.ascontiguousarray(part.vertices, dtype=np.float64).tobytes())
        h.update(np.ascontiguousarray(part.faces, dtype=np.int64).tobytes())
        h.update(np.ascontiguousarray(part.colours, dtype=np.float64).tobytes())
        h.update(json.dumps(part.material, sort_keys=True, default=str).encode())
        if part.lips is not None:
            h.update(np.ascontiguousarray(part.lips, dtype=np.float64).tobytes())
    return h.hexdigest()


@lru_cache(maxsize=6)
def _fingerprint(face_name: str) -> str:
    """:func:`face_fingerprint` of the loader's face (cached as the loader caches it)."""
    from stimuli.face.loader import load_face

    return face_fingerprint(load_face(face_name))


def _face(settings) -> dict:
    from stimuli.designs.pipeline.stimulus import face_table

    return {"name": settings.face, "fingerprint": _fingerprint(settings.face),
            "table": face_table(settings)}  # fmt: skip


# The stop detector's module as the previous version's sidecars (and so its keys) named it,
# before stimuli/designs/ was split into sub-packages.
DETECTOR_THEN = "stimuli/designs/landmarks.py"
DETECTOR_NOW = "stimuli/designs/speech/landmarks.py"


def speech_record(speech) -> dict | None:
    """A :class:`~stimuli.designs.speech.speech_audio.SpeechAudio` as that version keyed it:
    its samples' digest and its record, the detector's module under its old path."""
    if speech is None:
        return None
    record = json.loads(json.dumps(speech.record).replace(DETECTOR_NOW, DETECTOR_THEN))
    return {**audio_digest(speech.audio), "record": record}


def _settings(settings) -> dict:
    from stimuli.designs.pipeline.sidecar import settings_record

    return settings_record(settings)


def _software() -> dict:
    from stimuli.designs.pipeline.sidecar import software_versions

    return software_versions()


def vcv_key(text: str, design: dict, settings, speech=None) -> str:
    """A VCV token's key (``settings`` with its jittered rate; ``speech`` its
    :class:`~stimuli.designs.speech.speech_audio.SpeechAudio`, None when silent)."""
    return _key({"format": FORMAT, "input": text, "design": design,
                 "settings": _settings(settings), "face": _face(settings),
                 "speech": speech_record(speech), "software": _software()})  # fmt: skip


def step_key(plan, step, settings) -> str:
    """A continuum step's key."""
    from stimuli.designs.sets.continuum import design_record, input_label, step_tracks

    return _key({"format": FORMAT, "set": "continuum", "input": input_label(plan, step),
                 "design": design_record(plan, step),
                 "tracks": tracks_digest(step_tracks(plan, step)),
                 "settings": _settings(settings), "face": _face(settings),
                 "software": _software()})  # fmt: skip


PAIR_KEY_FIELDS = ("visual", "audio", "before", "after", "offset_ms", "align")


def pair_key(pair, place, prepared, settings, source_name: str) -> str:
    """A McGurk pair's key (``settings`` before its audio is set)."""
    return _key({
        "format": FORMAT, "set": "mcgurk",
        "pair": {k: getattr(pair, k) for k in PAIR_KEY_FIELDS} | {"name": pair.name},
        "visual_timing": prepared.visual_timing,
        "tracks": tracks_digest(prepared.tracks[pair.visual]),
        "placed_audio": audio_digest(place.audio), "placement": place.record(),
        "speech": {"source": source_name,
                   "visual": speech_record(prepared.speech[pair.visual]),
                   "audio": speech_record(prepared.speech[pair.audio])},
        "settings": _settings(settings), "face": _face(settings), "software": _software(),
    })  # fmt: skip
