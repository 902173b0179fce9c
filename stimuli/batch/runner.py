"""The one runner: every command's stimuli are rendered, resumed, locked, staged and written here.

:func:`run_specs` takes a list of :class:`~stimuli.batch.spec.StimulusSpec` (a design's rows,
a VCV set's tokens, a continuum's steps, McGurk pairs, ``lipstim say``'s one utterance) and an
output folder.  Holding the folder's lock (:class:`~stimuli.batch.folder.BatchFolder`), it
cleans what a killed run left, computes each stimulus's render key
(:func:`stimuli.batch.key.render_key`), keeps every stimulus whose finished marker has that
key and intact files, and renders the rest: in this process (one worker, with per-frame
progress), in a local pool of worker processes, or on a Dask cluster.  Each result is written
atomically as it arrives, its finished marker last.  A failing stimulus is recorded and the
others go on; the caller decides what a failure means.

A folder written by the previous version, whose sidecars carry a ``resume`` record instead of
a finished marker, is read: a stimulus whose recorded key is the one that version would
compute now (:mod:`stimuli.batch.legacy`) and whose files are intact gets a marker and is
kept.  A kept stimulus whose sidecar holds other set records (``annotation``) than this run
would write has them rewritten, without rendering.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from stimuli.batch.folder import BatchFolder
from stimuli.batch.spec import StimulusSpec
from stimuli.batch.tasks import make_tasks, stimulus_keys
from stimuli.batch.worker import NOT_KEPT, render_task, worker_env
from visemes.errors import LipstimError


@dataclass
class Run:
    """What :func:`run_specs` did: one outcome per spec (``id``, ``stem``, ``key``,
    ``status``: rendered, skipped, failed or interrupted, and for a failure its ``error``),
    the renders run, the backend and the seconds."""

    outcomes: list[dict]
    backend: dict
    renders: int = 0
    seconds: float = 0.0
    interrupted: bool = False

    def count(self, status: str) -> int:
        return sum(o["status"] == status for o in self.outcomes)

    def raise_failed(self) -> None:
        """A :class:`LipstimError` naming the first failed stimulus and its error, if any
        failed (the set commands stop there; ``lipstim batch`` reports them)."""
        failed = [o for o in self.outcomes if o["status"] in ("failed", "interrupted")]
        if failed:
            o = failed[0]
            more = f" ({len(failed) - 1} more failed)" if len(failed) > 1 else ""
            message = f"{o['id']}: {o.get('error') or 'not rendered'}{more}"
            if o.get("user_error") is False:  # a bug: keep its traceback
                raise RuntimeError(f"{message}\n{o.get('traceback', '')}")
            raise LipstimError(message)


def check_backend(workers: int | None, dask: str | None) -> None:
    """A bad ``--workers`` or ``--dask`` is an error before anything is written."""
    if workers is not None and workers < 1:
        raise LipstimError(f"--workers {workers}: give at least 1")
    if dask is not None:
        from stimuli.batch.cluster import parse_address

        parse_address(dask)


def check_specs(specs: Sequence[StimulusSpec]) -> None:
    """Check every input-text stimulus as the renderer will
    (:func:`~stimuli.designs.pipeline.stimulus.check_stimulus`), before anything is written: a bad
    input, setting, audio file or face is a one-line error and leaves no folder behind.
    Recipes were checked when they were made (their planners)."""
    from stimuli.designs.pipeline.stimulus import check_stimulus
    from visemes.limits import check_utterance

    seen = set()
    for spec in specs:
        if spec.recipe is not None and hasattr(spec.recipe, "segments"):
            check_utterance(spec.recipe.segments)  # a timed input (TextGrid, segment file)
        key = (spec.text, spec.settings)
        if spec.recipe is None and key not in seen:
            seen.add(key)
            check_stimulus(spec.text, spec.settings)


def run_specs(
    specs: Sequence[StimulusSpec],
    out_dir: str | Path,
    *,
    workers: int | None = None,
    dask: str | None = None,
    gl: str | None = None,
    force: bool = False,
    start_method: str = "spawn",
    on_frame: Callable[[str, int, int], None] | None = None,
    on_result: Callable[[dict], None] | None = None,
    on_locked: Callable[[BatchFolder], None] | None = None,
    on_end: Callable[[Run], None] | None = None,
    outcome_extra: Callable[[StimulusSpec, dict], dict] | None = None,
    bar: bool = False,
) -> Run:
    """Render ``specs`` into ``out_dir``; returns the :class:`Run`.

    ``workers``: local worker processes (default: the CPU count, at most one per render; one
    renders in this process, with ``on_frame(name, done, total)`` after every frame);
    ``dask``: a scheduler address or ``local:N`` instead; ``force``: render finished stimuli
    again; ``on_result(outcome)`` after each stimulus is stored; ``on_locked(folder)`` once the
    lock is held; ``on_end(run)`` still holding it, also after an interruption (a report);
    ``outcome_extra(spec, digests)``: more items for each outcome; ``bar``: a progress bar
    per stimulus on a terminal.
    """
    from stimuli.designs.pipeline.sidecar import software_versions

    check_backend(workers, dask)
    check_specs(specs)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    folder = BatchFolder(out_dir)
    started = time.perf_counter()
    with folder.lock():
        folder.clean({s.folder for s in specs})
        if on_locked is not None:
            on_locked(folder)
        versions = software_versions()
        staging = None if dask else str(folder.staging)
        keys, found, digests = stimulus_keys(specs, versions)
        outcomes = [
            {"id": s.id, "stem": s.stem, "text": s.text, "levels": s.levels, "hash": k}
            | (outcome_extra(s, d) if outcome_extra else {})
            for s, k, d in zip(specs, keys, digests, strict=True)
        ]
        todo = set()
        for i, spec in enumerate(specs):
            if not force and _kept(folder, spec, keys[i]):
                outcomes[i]["status"] = "skipped"
            else:
                outcomes[i]["status"] = "interrupted"  # until its result arrives
                todo.add(i)
        work = make_tasks(specs, versions, todo, keys, found, digests, folder, gl, staging)
        tasks = [task for task, _ in work]
        n_workers = min(workers or os.cpu_count() or 1, len(tasks)) if tasks else 1
        backend = (
            {"kind": "dask", "address": dask} if dask else {"kind": "local", "workers": n_workers}
        )
        run = Run(outcomes, backend)
        progress = _bar(len(todo)) if bar else None
        results = None
        try:
            if not todo:
                results = iter(())
            elif dask:
                from stimuli.batch.cluster import dask_results

                results = dask_results(tasks, dask)
            elif n_workers == 1:
                results = _here(tasks, on_frame)
            else:
                from stimuli.batch.pool import run_pool

                results = run_pool(
                    render_task, tasks, n_workers, start_method, env=worker_env(n_workers)
                )
            for j, result in results:
                task, indices = work[j]
                run.renders += result.get("source") == "rendered"
                for i in indices:
                    _settle(folder, specs[i], keys[i], task, result, outcomes[i])
                    if progress is not None:
                        progress.update(1)
                        failed = run.count("failed")
                        if failed:
                            progress.set_postfix(failed=failed)
                    if on_result is not None:
                        on_result(outcomes[i])
        except KeyboardInterrupt:
            run.interrupted = True
            raise
        finally:
            if hasattr(results, "close"):
                results.close()  # stops the workers (or the cluster) before the lock goes
            if progress is not None:
                progress.close()
            run.seconds = round(time.perf_counter() - started, 3)
            if on_end is not None:
                on_end(run)
    return run


def _here(tasks, on_frame):
    """Run the tasks one after another in this process (the face stays loaded)."""
    state = {"on_frame": on_frame}
    for j, task in enumerate(tasks):
        yield j, render_task(task, state)


def _kept(folder: BatchFolder, spec: StimulusSpec, key: str) -> bool:
    """True if ``spec`` is finished with ``key`` (its marker, or a sidecar of the previous
    version with its key: then it gets a marker); its set records are brought up to date."""
    if not folder.finished(spec.id, key):
        from stimuli.batch.legacy import adopt

        if not adopt(folder, spec, key):
            return False
    if spec.annotation:
        folder.annotate(spec.id, spec.stem, dict(spec.annotation))
    return True


def _store(folder: BatchFolder, spec: StimulusSpec, key: str, files: dict) -> list[str]:
    """Check a worker's files against their own sidecar, then write them into place."""
    sidecar_name = f"{spec.id}.json"
    if sidecar_name not in files:
        raise LipstimError(f"the worker returned no sidecar {sidecar_name}")
    sidecar = json.loads(files[sidecar_name])
    for name, digest in sidecar.get("sha256", {}).items():
        if name not in files or hashlib.sha256(files[name]).hexdigest() != digest:
            raise LipstimError(f"{name} arrived damaged or not at all (sha256 differs)")
    info = {"text": spec.text, "levels": {k: show(v) for k, v in spec.levels.items()}}
    return sorted(folder.write_stimulus(spec.id, spec.stem, key, files, info))


def show(value) -> str:
    """A factor level as text: ``640x480``, ``0.5``, ``b``."""
    if isinstance(value, tuple):
        return "x".join(map(str, value))
    return f"{value:g}" if isinstance(value, float) else str(value)


def _settle(folder, spec: StimulusSpec, key: str, task, result: dict, outcome: dict):
    """Store one stimulus of a task's result (or record its failure) in ``outcome``."""
    member = result.get("members", {}).get(spec.id, result)
    outcome.update(
        seconds=member.get("seconds", result.get("seconds")), worker=result.get("worker")
    )
    if result.get("worker_crashes"):  # its first worker died; a fresh one made it
        outcome["worker_crashes"] = result["worker_crashes"]
    if spec.degradation:
        outcome["degraded_from"] = {
            "stem": task.source_stem or NOT_KEPT,
            "video": result.get("source", "not made"),  # rendered in this task, or finished
        }
    if member.get("ok"):
        try:
            outcome["files"] = _store(folder, spec, key, member["files"])
            outcome["status"] = "rendered"
        except (LipstimError, OSError, ValueError) as exc:
            outcome.update(status="failed", error=f"writing its files: {exc}")
    else:
        outcome.update(status="failed", error=member.get("error"))
        if member.get("traceback"):
            outcome["traceback"] = member["traceback"]
        if "user_error" in member:
            outcome["user_error"] = member["user_error"]


def _bar(total: int):
    if total == 0 or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc="rendering", unit="stim", file=sys.stderr, smoothing=0.1)
