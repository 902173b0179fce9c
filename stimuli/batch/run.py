"""Running a whole design: skip what is finished, render the rest, write the set and a report.

:func:`run_batch` takes the output folder's lock, cleans what a killed run left, hashes each
stimulus's inputs (text, every setting, the face table's bytes and the software versions),
skips every stimulus whose finished marker has that hash and intact files, renders the rest
in a local process pool or on a Dask cluster, writes each result as it arrives (atomically,
finished marker last), and ends with ``DIR/batch-report.json``, the trial-list hook and a
summary.  A failing stimulus is reported and the others go on.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import time
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path
from typing import TextIO

from stimuli.batch.design import Design, StimulusSpec
from stimuli.batch.folder import BatchFolder
from stimuli.batch.hooks import run_trial_list_hook
from stimuli.batch.tasks import make_tasks, stimulus_hashes
from stimuli.batch.worker import NOT_KEPT, render_task, worker_env
from stimuli.encode.files import write_atomic
from visemes.errors import LipstimError

REPORT_FORMAT = "lipstim-batch-report/1"
REPORT_NAME = "batch-report.json"
DESIGN_COPY = "batch-design.toml"


def plan_lines(design: Design, finished: list[bool] | None = None) -> list[str]:
    """The expanded design as a table (``lipstim batch DESIGN --dry-run``)."""
    factor_names = list(design.factors)
    rows = [["#", "id", "files", "input", *factor_names] + (["status"] if finished else [])]
    for n, spec in enumerate(design.stimuli, start=1):
        row = [str(n), spec.id, spec.stem + "." + design.video, spec.text]
        row += [_show(spec.levels[k]) for k in factor_names]
        if finished:
            row.append("finished" if finished[n - 1] else "to render")
        rows.append(row)
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = [
        f"{design.name}: {len(design.stimuli)} stimuli"
        + (f" ({design.excluded} excluded)" if design.excluded else "")
        + " from "
        + " x ".join(f"{k} ({len(v)})" for k, v in design.factors.items())
    ]
    lines += [
        "  " + "  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in rows
    ]
    if any(s.degradation for s in design.stimuli):
        from stimuli.batch.tasks import groups

        lines.append(
            f"{len(groups(design))} render(s): each degraded version is made from the render "
            "of its stimulus"
        )
    if finished is not None:
        lines.append(f"{sum(finished)} finished, {len(finished) - sum(finished)} to render")
    return lines


def _show(value) -> str:
    if isinstance(value, tuple):
        return "x".join(map(str, value))
    return f"{value:g}" if isinstance(value, float) else str(value)


def finished_flags(design: Design, out_dir: str | Path) -> list[bool]:
    """Which stimuli of ``design`` are finished in ``out_dir`` (read-only; no lock)."""
    from stimuli.designs.stimulus import software_versions

    folder = BatchFolder(out_dir)
    hashes, _, _ = stimulus_hashes(design, software_versions())
    return [folder.finished(s.id, h) for s, h in zip(design.stimuli, hashes, strict=True)]


def _store(folder: BatchFolder, spec: StimulusSpec, input_hash: str, files: dict) -> list[str]:
    """Check a worker's files against their own sidecar, then write them into place."""
    sidecar_name = f"{spec.id}.json"
    if sidecar_name not in files:
        raise LipstimError(f"the worker returned no sidecar {sidecar_name}")
    sidecar = json.loads(files[sidecar_name])
    for name, digest in sidecar.get("sha256", {}).items():
        if name not in files or hashlib.sha256(files[name]).hexdigest() != digest:
            raise LipstimError(f"{name} arrived damaged or not at all (sha256 differs)")
    info = {"text": spec.text, "levels": {k: _show(v) for k, v in spec.levels.items()}}
    return sorted(folder.write_stimulus(spec.id, spec.stem, input_hash, files, info))


def run_batch(
    design: Design,
    out_dir: str | Path,
    *,
    workers: int | None = None,
    dask: str | None = None,
    gl: str | None = None,
    force: bool = False,
    quiet: bool = False,
    start_method: str = "spawn",
    stdout: TextIO | None = None,
    on_result: Callable[[dict], None] | None = None,
) -> dict:
    """Render ``design`` into ``out_dir``; returns the report (also in ``batch-report.json``).

    ``workers``: local worker processes (default: the CPU count, at most one per stimulus);
    ``dask``: a scheduler address or ``local:N`` instead; ``force``: render finished stimuli
    again; ``quiet``: no progress bar and no summary; ``on_result(outcome)`` is called after
    each stimulus is stored (benchmarks use it).
    """
    from stimuli.designs.stimulus import software_versions

    stdout = stdout or sys.stdout
    out_dir = Path(out_dir)
    if workers is not None and workers < 1:
        raise LipstimError(f"--workers {workers}: give at least 1")
    if dask is not None:
        from stimuli.batch.cluster import parse_address

        parse_address(dask)  # a bad address is an error before anything is written
    out_dir.mkdir(parents=True, exist_ok=True)
    folder = BatchFolder(out_dir)
    started = time.perf_counter()
    started_at = datetime.now(UTC).isoformat(timespec="seconds")
    with folder.lock():
        folder.clean({s.folder for s in design.stimuli})
        write_atomic(out_dir / DESIGN_COPY, design.raw)
        versions = software_versions()
        staging = None if dask else str(folder.staging)
        hashes, found, digests = stimulus_hashes(design, versions)
        outcomes: list[dict] = [
            {"id": s.id, "stem": s.stem, "text": s.text, "levels": s.levels, "hash": h}
            | _inputs(s, d)
            for s, h, d in zip(design.stimuli, hashes, digests, strict=True)
        ]
        todo = set()
        for i, spec in enumerate(design.stimuli):
            if not force and folder.finished(spec.id, hashes[i]):
                outcomes[i]["status"] = "skipped"
            else:
                outcomes[i]["status"] = "interrupted"  # until its result arrives
                todo.add(i)
        work = make_tasks(design, versions, todo, hashes, found, digests, folder, gl, staging)
        tasks = [task for task, _ in work]
        n_workers = min(workers or os.cpu_count() or 1, len(tasks))
        backend = (
            {"kind": "dask", "address": dask} if dask else {"kind": "local", "workers": n_workers}
        )
        bar = _bar(len(todo), quiet)
        interrupted = False
        results = None
        renders = 0  # renders run (a degraded version reuses its stimulus's render)
        try:
            if not todo:
                results = iter(())
            elif dask:
                from stimuli.batch.cluster import dask_results

                results = dask_results(tasks, dask)
            else:
                from stimuli.batch.pool import run_pool

                results = run_pool(
                    render_task, tasks, n_workers, start_method, env=worker_env(n_workers)
                )
            for j, result in results:
                task, indices = work[j]
                renders += result.get("source") == "rendered"
                for i in indices:
                    outcome = outcomes[i]
                    _settle(folder, design.stimuli[i], hashes[i], task, result, outcome)
                    if bar is not None:
                        bar.update(1)
                        failed = sum(o["status"] == "failed" for o in outcomes)
                        if failed:
                            bar.set_postfix(failed=failed)
                    if on_result is not None:
                        on_result(outcome)
        except KeyboardInterrupt:
            interrupted = True
            raise
        finally:
            if hasattr(results, "close"):
                results.close()  # stops the workers (or the cluster) before the lock goes
            if bar is not None:
                bar.close()
            counts = {
                k: sum(o["status"] == k for o in outcomes)
                for k in ("rendered", "skipped", "failed", "interrupted")
            }
            hook = "not run (the batch was interrupted)"
            if not interrupted:
                hook = "not run (not every stimulus finished)"
                if counts["failed"] == 0 and counts["interrupted"] == 0:
                    try:
                        hook = run_trial_list_hook(
                            out_dir, _sidecars(out_dir, design), design.trial_lists
                        )
                    except Exception as exc:  # another module's code: report, never lose the report
                        hook = f"failed: {type(exc).__name__}: {' '.join(str(exc).split())}"
            report = {
                "format": REPORT_FORMAT,
                "design": {"file": design.origin, "sha256": design.sha256, "name": design.name},
                "out_dir": str(out_dir.resolve()),
                "backend": backend,
                "started": started_at,
                "seconds": round(time.perf_counter() - started, 3),
                "counts": counts,
                "renders": renders,
                "ok": counts["failed"] == 0
                and counts["interrupted"] == 0
                and not hook.startswith("failed"),
                "trial_lists": hook,
                "stimuli": [{k: _jsonable(v) for k, v in o.items()} for o in outcomes],
            }
            write_atomic(out_dir / REPORT_NAME, json.dumps(report, indent=1) + "\n")
    if not quiet:
        for line in summary_lines(report, design, out_dir):
            print(line, file=stdout)
    return report


def _inputs(spec: StimulusSpec, digests: dict) -> dict:
    """The report's record of a stimulus's inputs (face, audio with its sha256, and a
    recipe's record: its speech source, continuum step or McGurk pair, and files)."""
    out = {"inputs": {"face": {"name": spec.settings.face, "sha256": digests["face"]}}}
    if digests.get("audio") is not None:
        out["inputs"]["audio"] = {"path": str(spec.settings.audio), "sha256": digests["audio"]}
    if spec.recipe is not None:
        record = spec.recipe.record()
        if spec.recipe.kind == "continuum":  # the plan's axes are in every step's sidecar
            record = {k: v for k, v in record.items() if k != "axes"}
        out["inputs"]["made_as"] = record
        if digests.get("files"):
            out["inputs"]["files"] = digests["files"]
    return out


def _settle(folder, spec: StimulusSpec, input_hash: str, task, result: dict, outcome: dict):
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
            outcome["files"] = _store(folder, spec, input_hash, member["files"])
            outcome["status"] = "rendered"
        except (LipstimError, OSError, ValueError) as exc:
            outcome.update(status="failed", error=f"writing its files: {exc}")
    else:
        outcome.update(status="failed", error=member.get("error"))
        if member.get("traceback"):
            outcome["traceback"] = member["traceback"]


def _jsonable(value):
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, tuple | list):
        return [_jsonable(v) for v in value]
    return value


def _sidecars(out_dir: Path, design: Design) -> list[dict]:
    """Every stimulus's sidecar with a ``batch`` key (id, stem, levels, files), design order."""
    out = []
    folder = BatchFolder(out_dir)
    for spec in design.stimuli:
        sidecar = json.loads((out_dir / f"{spec.stem}.json").read_text("utf-8"))
        marker = folder.read_marker(spec.id) or {}
        sidecar["batch"] = {
            "id": spec.id,
            "stem": spec.stem,
            "levels": {k: _jsonable(v) for k, v in spec.levels.items()},
            "files": sorted(marker.get("files", {})),
        }
        out.append(sidecar)
    return out


def _bar(total: int, quiet: bool):
    if quiet or total == 0 or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc="rendering", unit="stim", file=sys.stderr, smoothing=0.1)


def summary_lines(report: dict, design: Design, out_dir: Path) -> list[str]:
    """The end-of-run summary table."""
    c = report["counts"]
    b = report["backend"]
    how = f"Dask {b['address']}" if b["kind"] == "dask" else f"local, {b['workers']} worker(s)"
    if c["rendered"] + c["failed"] + c["interrupted"] == 0:
        how = "nothing to render"
    rendered = [o for o in report["stimuli"] if o["status"] == "rendered" and o.get("seconds")]
    per = sum(o["seconds"] for o in rendered) / len(rendered) if rendered else None
    lines = [
        f"{design.name}: {len(design.stimuli)} stimuli in {out_dir}/ ({how})",
        f"  rendered  {c['rendered']:>5}" + (f"   {per:.2f} s each in a worker" if per else ""),
        f"  skipped   {c['skipped']:>5}   finished before, inputs unchanged",
        f"  failed    {c['failed']:>5}",
    ]
    degraded = sum(o["status"] == "rendered" and "degraded_from" in o for o in report["stimuli"])
    if degraded:
        lines.insert(
            2,
            f"    of them {degraded} degraded version(s), made from {report['renders']} render(s) "
            "of their stimuli",
        )
    if c["interrupted"]:
        lines.append(f"  not run   {c['interrupted']:>5}")
    lines.append(f"  total     {len(design.stimuli):>5}   in {report['seconds']:.1f} s")
    failed = [o for o in report["stimuli"] if o["status"] == "failed"]
    if failed:
        lines.append("failed stimuli:")
        width = max(len(o["id"]) for o in failed)
        lines += [f"  {o['id']:<{width}}  {o.get('error')}" for o in failed]
    lines.append(f"trial lists: {report['trial_lists']}")
    lines.append(f"report: {out_dir / REPORT_NAME}")
    return lines
