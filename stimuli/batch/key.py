"""The render key: the sha256 of everything that determines a stimulus's files.

Every command renders through :func:`stimuli.batch.runner.run_specs`, and a stimulus is kept
(not rendered again) exactly when its finished marker holds the key this run computes and
every file it lists is intact (:class:`stimuli.batch.folder.BatchFolder`).  The key of a
:class:`~stimuli.batch.spec.StimulusSpec` covers:

* its stem (the files' names, which the sidecar lists), input text and every
  :class:`~stimuli.designs.pipeline.stimulus.Settings` field but the OpenGL platform (``gl``: it
  changes how, not what, is drawn; the default anti-aliasing is byte-identical on EGL and
  OSMesa);
* the face table's sha256 and, for a rigged mesh (``lipstim rig``), the mesh file's sha256;
* the audio WAV's sha256, a blink table's sha256 when it is given by path;
* the software versions (:func:`stimuli.designs.pipeline.sidecar.software_versions`);
* a recipe's record (:mod:`stimuli.batch.recipes`: a continuum's endpoints, spacing and
  alphas and the step; a speech source, voice, espeak-ng version and landmarks table; a
  McGurk pair, offset and alignment) and the sha256 of the files it reads (recordings);
* for a degraded version, its chain (every spec as checked), level name, the degradations
  table's sha256 and its source's stem.

Keys are added only where used, so a silent, undegraded stimulus has the key it had when
only ``lipstim batch`` used it (a folder written then is kept).  What a set writes into a
sidecar about the stimulus's place in the set (``annotation``, ``copy_of``) changes no
rendered byte and is not in the key: the same stimulus made by ``lipstim say``,
``lipstim vcv`` or a design file has one key.

lipstim's own code and data tables (views, lights, materials) are covered only through its
version: after changing them without changing the version, render again with ``--force``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from importlib import resources
from pathlib import Path

from stimuli.batch.sources import degradations_table_sha256, file_sha256
from stimuli.batch.spec import StimulusSpec
from visemes.errors import LipstimError
from visemes.inputfiles import parse_guard, read_input

FORMAT = "lipstim-batch-input/1"  # unchanged since lipstim batch introduced it: old folders resume


def render_key(
    spec: StimulusSpec, digests: dict, versions: dict, source_stem: str | None = None
) -> str:
    """sha256 (hex) of everything that determines ``spec``'s files.

    ``digests`` (:func:`input_digests`) holds the sha256 of the face table (``face``), of a
    rigged mesh's file (``face_files``, path -> sha256, or absent), of the audio WAV
    (``audio``, None without audio), of a blink table given by path (``blink_table``) and of
    the recipe's input files (``files``, path -> sha256); ``source_stem`` is the stem of the
    undegraded stimulus a degraded one is derived from (None if the design does not keep it).
    """
    settings = dataclasses.asdict(spec.settings)
    settings.pop("gl", None)
    payload = {
        "format": FORMAT,
        "stem": spec.stem,
        "text": spec.text,
        "settings": settings,
        "face_sha256": digests["face"],
        "software": versions,
    }
    if digests.get("face_files"):
        payload["face_files_sha256"] = digests["face_files"]
    if digests.get("audio") is not None:
        payload["audio_sha256"] = digests["audio"]
    if digests.get("blink_table") is not None:
        payload["blink_table_sha256"] = digests["blink_table"]
    if spec.recipe is not None:
        payload["recipe"] = spec.recipe.record()
        if digests.get("files"):
            payload["recipe_files_sha256"] = digests["files"]
    if spec.degradation:
        payload["degradation"] = {
            "chain": [str(s) for s in spec.degradation],
            "condition": spec.condition,
            "table_sha256": degradations_table_sha256(),
            "source_stem": source_stem,
        }
    blob = json.dumps(payload, sort_keys=True, separators=(",", ":"), default=_plain)
    return hashlib.sha256(blob.encode("utf-8")).hexdigest()


def _plain(value):
    """JSON for what the settings hold besides JSON types: a path as its text, a tuple (or
    other sequence) as a list."""
    return str(value) if isinstance(value, Path) else list(value)


def face_digest(face: str) -> str:
    """sha256 of a face table: a path, or the name of a face shipped in ``stimuli.face``.  A
    talker (a spec or a talker file) is the table it makes, as canonical JSON
    (:func:`stimuli.face.loader.face_data`): its parameters, the human head's table, the
    recipe's sizes and the targets' weights, so two spellings of one talker share a key."""
    from stimuli.face.talker import is_talker

    if is_talker(face):
        from stimuli.face.loader import face_data

        text = json.dumps(face_data(face).data, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()
    if "/" in face or face.endswith(".toml"):
        data = read_input(face, "table")
    else:
        data = resources.files("stimuli.face").joinpath("data", f"{face}.toml").read_bytes()
    return hashlib.sha256(data).hexdigest()


def face_files(face: str) -> dict[str, str]:
    """The files a face table reads besides itself, path -> sha256: a rig's mesh
    (``[mesh] path``, relative to the rig); ``{}`` for a built-in face or a face table."""
    if face.startswith("talker:") or not ("/" in face or face.endswith(".toml")):
        return {}
    import tomllib

    try:
        with parse_guard(face, "TOML"):
            table = tomllib.loads(read_input(face, "table").decode("utf-8"))
    except (LipstimError, ValueError):
        return {}  # the face loader reports it, with its file and line
    mesh = table.get("mesh") if table.get("meta", {}).get("kind") == "lipstim-rig" else None
    if not isinstance(mesh, dict) or not isinstance(mesh.get("path"), str):
        return {}
    path = Path(mesh["path"])
    path = path if path.is_absolute() else Path(face).parent / path
    return {str(path): file_sha256(path)} if path.is_file() else {}


def input_digests(specs: list[StimulusSpec]) -> list[dict]:
    """Per stimulus, the sha256 of its face table (and a rig's mesh), audio file, blink table
    file and recipe's input files (each file read once)."""
    cache: dict[tuple[str, str], object] = {}

    def digest(kind: str, path: str):
        if (kind, path) not in cache:
            how = {"face": face_digest, "face_files": face_files, "file": file_sha256}[kind]
            cache[kind, path] = how(path)
        return cache[kind, path]

    out = []
    for spec in specs:
        s = spec.settings
        audio = str(s.audio) if s.audio is not None else None
        row = {"face": digest("face", s.face), "audio": digest("file", audio) if audio else None}
        if digest("face_files", s.face):
            row["face_files"] = digest("face_files", s.face)
        if s.blinks != "none" and ("/" in s.blink_table or s.blink_table.endswith(".toml")):
            row["blink_table"] = digest("file", s.blink_table)
        if spec.recipe is not None:
            row["files"] = {p: digest("file", p) for p in spec.recipe.input_files()}
        out.append(row)
    return out


def tracks_digest(tracks) -> str:
    """sha256 (hex) of a :class:`~coarticulation.tracks.Tracks`: its frame rate, channels,
    method, parameters and segments (canonical JSON), then its values (float64 bytes)."""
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
    """sha256 (hex) and rate of an :class:`~stimuli.encode.audio.Audio`'s samples (None
    for None)."""
    if audio is None:
        return None
    import numpy as np

    samples = np.ascontiguousarray(audio.samples)
    return {"samples_sha256": hashlib.sha256(samples.tobytes()).hexdigest(), "rate_hz": audio.rate}
