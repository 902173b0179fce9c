"""Resuming a set: a token whose finished files already hold what this run would write is
kept, not rendered again.

A token's **render key** (:func:`render_key`) is the sha256 of a canonical JSON (sorted keys,
no spaces) of everything that determines its files:

* the input (the token's text) and its design record (set, token, repetition, jitter,
  ``copy_of``);
* the settings record (:func:`stimuli.designs.sidecar.settings_record`: frame rate, size,
  view, face, method, rate after jitter, quality, lights, frames, lead-in/out, ...);
* the face: its name, origin and a fingerprint of its geometry, colours, landmarks and rig
  (:func:`face_fingerprint`), and its TOML table (what the renderer reads of it), so an
  edited face renders again;
* the speech audio, if any: the samples' sha256 and the record the sidecar keeps of it;
* the software versions (:func:`stimuli.designs.sidecar.software_versions`: lipstim and its
  dependencies, Python, ffmpeg).

When a token has been written its sidecar gets ``"resume": {"format", "key", "covers"}``.  On a
rerun :func:`finished` says the token is done when its sidecar parses, holds the same key,
and every file its ``sha256`` lists exists with that checksum (the files are read, never
written).  Anything else (no sidecar, another key, a missing or changed file) renders the
token again.  An interrupted run leaves only finished files (every file is written
atomically, the sidecar last), so a rerun picks up where it stopped.

``lipstim vcv``, ``lipstim continuum`` and ``lipstim mcgurk`` resume this way.  A continuum
step's or a McGurk pair's key covers its tracks (:func:`tracks_digest`) rather than its text,
and a McGurk pair's also the placed audio's samples (:func:`audio_digest`) and offset.

lipstim's own code and data tables (views, lights, materials) are covered only through its
version: after changing them without changing the version, render again with ``--force``.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from stimuli.encode.files import sha256

FORMAT = "lipstim-resume/1"
COVERS = (
    "input",
    "design",
    "settings",
    "face (name, origin, geometry, colours, landmarks, rig, its table)",
    "speech audio",
    "software versions",
)


def face_fingerprint(face) -> str | None:
    """sha256 (hex) of a face's name, origin, rig record, landmarks and every part's vertices,
    triangles, colours, material and lip weights (float64 / int64 bytes, parts and landmarks
    in name order); None for no face."""
    if face is None:
        return None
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


def face_record(face, settings) -> dict:
    """What of the face goes into a key: the settings' face name, :func:`face_fingerprint`
    and its TOML table (None for no face)."""
    from stimuli.designs.stimulus import face_table

    return {
        "name": settings.face,
        "fingerprint": face_fingerprint(face),
        "table": face_table(settings) if face is not None else None,
    }


def tracks_digest(tracks) -> str:
    """sha256 (hex) of a :class:`~coarticulation.tracks.Tracks`: its frame rate, channels,
    method, parameters and segments (canonical JSON), then its values (float64 bytes)."""
    import dataclasses

    import numpy as np

    head = {
        "fps": str(tracks.fps),
        "channels": list(tracks.channels),
        "method": tracks.method,
        "params": tracks.params,
        "segments": [dataclasses.asdict(seg) for seg in tracks.segments],
    }
    h = hashlib.sha256(json.dumps(head, sort_keys=True, default=str).encode())
    h.update(np.ascontiguousarray(tracks.values, dtype=np.float64).tobytes())
    return h.hexdigest()


def audio_digest(audio) -> dict | None:
    """sha256 (hex) and rate of an :class:`~stimuli.encode.audio.Audio`'s int16 samples."""
    if audio is None:
        return None
    import numpy as np

    samples = np.ascontiguousarray(audio.samples)
    return {"samples_sha256": hashlib.sha256(samples.tobytes()).hexdigest(), "rate_hz": audio.rate}


def speech_record(speech) -> dict | None:
    """What of a token's speech (:class:`~stimuli.designs.speech_audio.SpeechAudio`) goes
    into its key: the samples' sha256 and rate, and its sidecar record."""
    if speech is None:
        return None
    return {**audio_digest(speech.audio), "record": speech.record}


def render_key(parts: dict) -> str:
    """sha256 (hex) of ``parts`` as canonical JSON (sorted keys, compact separators)."""
    text = json.dumps(parts, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def resume_record(key: str, covers: tuple[str, ...] = COVERS) -> dict:
    """The sidecar's ``resume`` record: ``covers`` says what the key was made of."""
    return {"format": FORMAT, "key": key, "covers": list(covers)}


def finished(sidecar_path: str | Path, key: str) -> bool:
    """True when the token at ``sidecar_path`` was written with render key ``key`` and every
    file its sidecar lists still has the checksum recorded there."""
    path = Path(sidecar_path)
    try:
        sidecar = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    if not isinstance(sidecar, dict) or sidecar.get("resume", {}).get("key") != key:
        return False
    digests = sidecar.get("sha256")
    if not isinstance(digests, dict) or not digests:
        return False
    for name, digest in digests.items():
        file = path.parent / name
        if not file.is_file() or sha256(file) != digest:
            return False
    return True
