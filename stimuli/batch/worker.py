"""Rendering one batch task in a worker process, returning its files' bytes.

The same :func:`render_task` runs in a local pool process and on a Dask worker.  A task is
one render and every stimulus made from it: the rendered stimulus itself (when the design has
it, the ``none`` degradation level) and each degraded version
(:func:`stimuli.designs.video.degrade_video.degrade_video` on the rendered video, with the same
audio placed again).  So a stimulus is rendered once however many degradations it gets; when
it was finished before, the client sends its files and nothing is rendered.  A continuum
step, spoken token or McGurk pair is rendered by its recipe (:mod:`stimuli.batch.recipes`),
whose speech is placed again for each degraded version.  The worker works
in a private scratch folder, reads every file back and deletes the folder: the files travel
to the process that holds the output folder's lock, which alone writes them (atomically) into
place.  So workers need no disk shared with the client, and a local run and a Dask run
produce the same bytes.
"""

from __future__ import annotations

import json
import os
import socket
import tempfile
import time
import traceback
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

from stimuli.designs.pipeline.sidecar import sidecar_text
from stimuli.designs.pipeline.stimulus import Settings
from visemes.errors import LipstimError


@dataclass(frozen=True)
class Member:
    """One stimulus a task makes: the rendered stimulus itself, or a degraded version of it."""

    id: str
    stem: str  # folder/id below the output folder
    hash: str  # the input hash its finished marker will record
    degradation: tuple = ()  # Specs applied to the rendered video; () for the stimulus itself
    condition: str | None = None  # the degradation level (its sidecar's condition)
    annotation: dict | None = None  # records added to its sidecar (a set's ``design`` record)
    copy: bool = False  # the rendered stimulus's files under this member's names


@dataclass(frozen=True)
class Task:
    """One render and the stimuli made from it: every stimulus of the design with this text
    and these settings, which differ only in their degradation (the unfinished ones)."""

    id: str  # the first member's id (for messages and Dask keys)
    text: str
    settings: Settings
    members: tuple[Member, ...]
    digests: dict  # sha256 the hash was computed with: {"face": ..., "audio": ... or None}
    versions: dict  # software versions the hash was computed with
    source_stem: str | None = None  # the design's undegraded stimulus of this group, if any
    source_files: dict | None = None  # its finished files (mp4, sidecar, tracks, TextGrid)
    staging: str | None = None  # scratch folder root (None: the system's temporary folder)
    recipe: object = None  # a continuum step, spoken token or McGurk pair (batch.recipes)


NOT_KEPT = "not kept (the design has no undegraded level of this stimulus)"


def worker_env(n_workers: int) -> dict[str, str]:
    """Environment for local workers.  With several workers, each gets one llvmpipe
    rasteriser thread (``LP_NUM_THREADS=1``) unless the user set it: the workers already fill
    the cores, and llvmpipe's own threads then only compete with them (measured on 2 cores:
    1.82 instead of 1.41 stimuli/s at 64x48).  The pixels do not depend on it."""
    if n_workers > 1 and "LP_NUM_THREADS" not in os.environ:
        return {"LP_NUM_THREADS": "1"}
    return {}


def _memory() -> tuple[float, float]:
    """(current RSS, peak RSS) of this process in MiB."""
    import resource

    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux
    try:
        import psutil

        rss = psutil.Process().memory_info().rss / 2**20
    except ImportError:  # pragma: no cover - psutil comes with distributed
        rss = peak
    return round(rss, 1), round(peak, 1)


def _collect(sidecar_path: Path) -> dict[str, bytes]:
    """A stimulus's files as its sidecar lists them, with the sidecar, by path relative to
    its folder (``aba.mp4``, ``aba_frames/aba_00000.png``, ``aba.json``)."""
    folder = sidecar_path.parent
    sidecar = json.loads(sidecar_path.read_bytes())
    names = [*sidecar.get("sha256", {}), sidecar_path.name]
    return {name: (folder / name).read_bytes() for name in names}


def _renamed(files: dict[str, bytes], old: str, new: str) -> dict[str, bytes]:
    """A stimulus's files (:func:`_collect`) under another stem: ``old`` -> ``new`` in every
    name and in its sidecar's ``files`` and ``sha256`` records (a byte copy otherwise)."""
    sidecar = json.loads(files[f"{old}.json"])

    def rename(name: str) -> str:
        if not name.startswith(old):
            raise LipstimError(f"{name} does not start with its stimulus's name {old}")
        return new + name[len(old) :]

    sidecar["files"] = {k: rename(v) for k, v in sidecar["files"].items()}
    sidecar["sha256"] = {rename(k): v for k, v in sidecar["sha256"].items()}
    out = {rename(k): v for k, v in files.items() if k != f"{old}.json"}
    out[f"{new}.json"] = sidecar_text(sidecar).encode()
    return out


def _annotated(files: dict[str, bytes], stimulus_id: str, annotation: dict | None) -> dict:
    """``files`` with ``annotation``'s records set in the sidecar."""
    if not annotation:
        return files
    name = f"{stimulus_id}.json"
    sidecar = json.loads(files[name]) | annotation
    return {**files, name: sidecar_text(sidecar).encode()}


def _no_partial_files(folder: Path) -> None:
    for path in folder.rglob(".*"):
        if path.is_file():
            raise LipstimError(f"a partial file {path.name} was left by the renderer")


def _check_inputs(task: Task, worker: dict, state: dict) -> None:
    """The worker's software and input files must be those the client hashed."""
    from stimuli.designs.pipeline.stimulus import software_versions

    versions = state.get("versions")
    if versions is None:
        versions = state["versions"] = software_versions()
    if versions != task.versions:
        differ = sorted(
            k for k in set(versions) | set(task.versions) if versions.get(k) != task.versions.get(k)
        )
        raise LipstimError(
            f"worker {worker['host']} has other software than the client ("
            + "; ".join(
                f"{k}: {versions.get(k)} here, {task.versions.get(k)} there" for k in differ
            )
            + "); install the same versions on every worker"
        )
    audio = task.settings.audio
    if audio is not None and task.digests.get("audio") is not None:
        key = ("audio", str(audio), task.digests["audio"])
        if key not in state.setdefault("checked", set()):
            from stimuli.batch.sources import file_sha256

            if not Path(audio).is_file() or file_sha256(audio) != task.digests["audio"]:
                raise LipstimError(
                    f"audio {audio} on worker {worker['host']} is missing or differs from the "
                    "client's; give every worker the same WAV file at the same path"
                )
            state["checked"].add(key)
    for path, digest in (task.digests.get("files") or {}).items():
        key = ("file", path, digest)
        if key not in state.setdefault("checked", set()):
            from stimuli.batch.sources import file_sha256

            if not Path(path).is_file() or file_sha256(path) != digest:
                raise LipstimError(
                    f"{path} on worker {worker['host']} is missing or differs from the "
                    "client's; give every worker the same recordings at the same path"
                )
            state["checked"].add(key)
    if task.recipe is not None:  # its speech engine is the client's (checked once per source)
        key = ("recipe", task.recipe.kind, getattr(task.recipe, "speech", None))
        if key not in state.setdefault("checked", set()):
            task.recipe.check(worker["host"])
            state["checked"].add(key)


def _face(task: Task, worker: dict, state: dict):
    from stimuli.face.loader import load_face

    faces = state.setdefault("faces", {})
    key = (task.settings.face, task.digests["face"])
    if key not in faces:
        from stimuli.batch.key import face_digest

        if face_digest(task.settings.face) != task.digests["face"]:
            raise LipstimError(
                f"face {task.settings.face} on worker {worker['host']} differs from the "
                "client's; give every worker the same face file"
            )
        faces[key] = load_face(task.settings.face)
    return faces[key]


def placed_audio(settings: Settings, sidecar: dict, audio=None):
    """The stimulus's audio placed on its timeline again, ``(int16 samples, rate)``, exactly as
    :func:`~stimuli.designs.pipeline.stimulus.render_stimulus` placed it (checked against its sidecar),
    or None without audio.  A degraded version gets the same audio.  ``audio`` is the
    :class:`~stimuli.encode.audio.Audio` before placement (a recipe's speech); without it,
    ``settings.audio``'s WAV."""
    from stimuli.encode.audio import place_audio, read_wav

    if audio is None and settings.audio is None:
        return None
    samples, record = place_audio(
        audio if audio is not None else read_wav(settings.audio),
        sidecar["frame_count"],
        Fraction(sidecar["fps"]),
        settings.audio_offset_ms,
        sidecar["lead_in_frames"],
    )
    rendered = sidecar.get("audio") or {}
    if any(rendered.get(k) != v for k, v in record.items()):
        raise LipstimError("the audio placed for the degraded copy differs from the rendered one")
    return samples, record["rate_hz"]


def _failure(exc: BaseException) -> dict:
    message = str(exc) if isinstance(exc, LipstimError) else f"{type(exc).__name__}: {exc}"
    return {
        "ok": False,
        "error": " ".join(message.split()) or type(exc).__name__,
        "traceback": traceback.format_exc(),
        "user_error": isinstance(exc, LipstimError),  # a bad input, not a bug
    }


def _make(task: Task, tmp: Path, state: dict, worker: dict) -> tuple[dict, str]:
    """Render (or unpack) the task's stimulus, degrade it for each member; -> member results."""
    from stimuli.designs.pipeline.stimulus import render_stimulus
    from stimuli.designs.video.degrade_video import degrade_video

    root = tmp / "set"  # laid out like the output folder, so relative paths hold there too
    results: dict[str, dict] = {}
    s = task.settings
    degraded = any(m.degradation for m in task.members)  # they need the audio placed again
    start = time.perf_counter()
    if task.source_files is not None:  # finished before: degrade its files, do not render
        source = root / f"{task.source_stem}.mp4"
        source.parent.mkdir(parents=True, exist_ok=True)
        for name, data in task.source_files.items():
            (source.parent / name).parent.mkdir(parents=True, exist_ok=True)
            (source.parent / name).write_bytes(data)
        how = "finished"
        speech = task.recipe.audio(s) if task.recipe is not None and degraded else None
    else:
        source = root / f"{task.source_stem}.mp4" if task.source_stem else None
        source = source or tmp / "not-kept" / f"{task.id}.mp4"
        face = _face(task, worker, state)
        report = state.get("on_frame")  # (name, done, total), when run in the caller's process
        name = task.members[0].id + ".mp4"
        progress = (lambda done, total: report(name, done, total)) if report else None
        if task.recipe is not None:  # a continuum step, spoken token or McGurk pair
            speech = task.recipe.render(source, s, face, progress=progress)
        else:
            render_stimulus(task.text, source, s, face=face, progress=progress)
            speech = None
        how = "rendered"
    sidecar_path = source.with_suffix(".json")
    for m in task.members:
        if not m.degradation:
            files = _collect(sidecar_path)
            if m.copy:
                files = _renamed(files, source.stem, m.id)
            results[m.id] = {"ok": True, "files": _annotated(files, m.id, m.annotation)}
            results[m.id]["seconds"] = round(time.perf_counter() - start, 3)
    audio = placed_audio(s, json.loads(sidecar_path.read_bytes()), speech) if degraded else None
    for m in task.members:
        if not m.degradation:
            continue
        t0 = time.perf_counter()
        out = root / f"{m.stem}.mp4"
        try:
            degrade_video(
                source, out, m.degradation, condition=m.condition, crf=s.crf, preset=s.preset,
                webm=out.with_suffix(".webm") if s.webm else None, webm_crf=s.webm_crf,
                audio=audio, audio_codec=s.audio_codec,
                source_label=None if task.source_stem else NOT_KEPT,
            )  # fmt: skip
            files = _annotated(_collect(out.with_suffix(".json")), m.id, m.annotation)
            results[m.id] = {"ok": True, "files": files}
        except Exception as exc:  # one failing degradation must not stop the others
            results[m.id] = _failure(exc)
        results[m.id]["seconds"] = round(time.perf_counter() - t0, 3)
    _no_partial_files(tmp)
    return results, how


def render_task(task: Task, state: dict) -> dict:
    """Make ``task``'s stimuli; never raises.  ``state`` is this worker's cache (faces,
    versions).

    Returns ``{"ok", "id", "members": {id: {"ok", "files": {relative path: bytes},
    "seconds"} or {"ok": False, "error", "traceback"}}, "source", "seconds", "worker"}``; or,
    when the render itself failed, ``ok`` false with ``error`` (one line) and ``traceback``.
    """
    start = time.perf_counter()
    worker = {"host": socket.gethostname(), "pid": os.getpid()}
    try:
        _check_inputs(task, worker, state)
        if task.staging:
            Path(task.staging).mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(prefix=f"{task.id}.", dir=task.staging) as tmp:
            members, how = _make(task, Path(tmp), state, worker)
        result = {
            "ok": all(r["ok"] for r in members.values()),
            "id": task.id,
            "members": members,
            "source": how,
        }
    except Exception as exc:  # a failing stimulus must not stop the others
        result = {"id": task.id, **_failure(exc)}
    rss, peak = _memory()
    result["seconds"] = round(time.perf_counter() - start, 3)
    result["worker"] = {**worker, "rss_mb": rss, "peak_rss_mb": peak}
    return result
