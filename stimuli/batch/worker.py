"""Rendering one batch task in a worker process, returning its files' bytes.

The same :func:`render_task` runs in a local pool process and on a Dask worker.  It renders
into a private scratch folder, reads every file back and deletes the folder: the files travel
to the process that holds the output folder's lock, which alone writes them (atomically) into
place.  So workers need no disk shared with the client, and a local run and a Dask run
produce the same bytes.
"""

from __future__ import annotations

import hashlib
import os
import socket
import tempfile
import time
import traceback
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from stimuli.designs.stimulus import Settings
from visemes.errors import LipstimError


@dataclass(frozen=True)
class Task:
    """One stimulus to render, with what the result must match."""

    id: str
    text: str
    settings: Settings
    hash: str  # the input hash the finished marker will record
    face_digest: str  # sha256 of the face table the hash was computed with
    versions: dict  # software versions the hash was computed with
    staging: str | None = None  # scratch folder root (None: the system's temporary folder)


def worker_env(n_workers: int) -> dict[str, str]:
    """Environment for local workers.  With several workers, each gets one llvmpipe
    rasteriser thread (``LP_NUM_THREADS=1``) unless the user set it: the workers already fill
    the cores, and llvmpipe's own threads then only compete with them (measured on 2 cores:
    1.82 instead of 1.41 stimuli/s at 64x48).  The pixels do not depend on it."""
    if n_workers > 1 and "LP_NUM_THREADS" not in os.environ:
        return {"LP_NUM_THREADS": "1"}
    return {}


def face_digest(face: str) -> str:
    """sha256 of a face table: a path, or the name of a face shipped in ``stimuli.face``."""
    if "/" in face or face.endswith(".toml"):
        data = Path(face).read_bytes()
    else:
        data = resources.files("stimuli.face").joinpath("data", f"{face}.toml").read_bytes()
    return hashlib.sha256(data).hexdigest()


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


def _collect(folder: Path) -> dict[str, bytes]:
    files = {}
    for path in sorted(folder.rglob("*")):
        if path.is_file():
            if path.name.startswith("."):
                raise LipstimError(f"a partial file {path.name} was left by the renderer")
            files[path.relative_to(folder).as_posix()] = path.read_bytes()
    return files


def render_task(task: Task, state: dict) -> dict:
    """Render ``task``; never raises.  ``state`` is this worker's cache (faces, versions).

    Returns ``{"ok", "id", "files": {relative path: bytes}, "seconds", "worker", ...}``, or
    with ``ok`` false, ``error`` (one line) and ``traceback``.
    """
    from stimuli.designs.stimulus import render_stimulus, software_versions
    from stimuli.face.face import load_face

    start = time.perf_counter()
    worker = {"host": socket.gethostname(), "pid": os.getpid()}
    try:
        versions = state.get("versions")
        if versions is None:
            versions = state["versions"] = software_versions()
        if versions != task.versions:
            differ = sorted(
                k
                for k in set(versions) | set(task.versions)
                if versions.get(k) != task.versions.get(k)
            )
            raise LipstimError(
                f"worker {worker['host']} has other software than the client ("
                + "; ".join(
                    f"{k}: {versions.get(k)} here, {task.versions.get(k)} there" for k in differ
                )
                + "); install the same versions on every worker"
            )
        faces = state.setdefault("faces", {})
        key = (task.settings.face, task.face_digest)
        if key not in faces:
            if face_digest(task.settings.face) != task.face_digest:
                raise LipstimError(
                    f"face {task.settings.face} on worker {worker['host']} differs from the "
                    "client's; give every worker the same face file"
                )
            faces[key] = load_face(task.settings.face)
        if task.staging:
            Path(task.staging).mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(prefix=f"{task.id}.", dir=task.staging) as tmp:
            render_stimulus(task.text, Path(tmp) / f"{task.id}.mp4", task.settings, face=faces[key])
            files = _collect(Path(tmp))
        rss, peak = _memory()
        return {
            "ok": True,
            "id": task.id,
            "files": files,
            "seconds": round(time.perf_counter() - start, 3),
            "worker": {**worker, "rss_mb": rss, "peak_rss_mb": peak},
        }
    except Exception as exc:  # a failing stimulus must not stop the others
        rss, peak = _memory()
        message = str(exc) if isinstance(exc, LipstimError) else f"{type(exc).__name__}: {exc}"
        return {
            "ok": False,
            "id": task.id,
            "error": " ".join(message.split()) or type(exc).__name__,
            "traceback": traceback.format_exc(),
            "seconds": round(time.perf_counter() - start, 3),
            "worker": {**worker, "rss_mb": rss, "peak_rss_mb": peak},
        }
