"""Running a whole design: its rows through the one runner, then the trial lists and a report.

:func:`run_batch` hands the design's stimuli to :func:`stimuli.batch.runner.run_specs` (which
locks the folder, keeps what is finished with the same render key, renders the rest in a
local process pool or on a Dask cluster and writes each result atomically), copies the design
file into the folder, and ends with ``DIR/batch-report.json``, the trial-list hook and a
summary.  A failing stimulus is reported and the others go on.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path
from typing import TextIO

from stimuli.batch.design import Design
from stimuli.batch.folder import BatchFolder
from stimuli.batch.hooks import run_trial_list_hook
from stimuli.batch.runner import Run, run_specs, show
from stimuli.batch.spec import StimulusSpec
from stimuli.batch.tasks import stimulus_keys
from stimuli.encode.files import write_atomic

REPORT_FORMAT = "lipstim-batch-report/1"
REPORT_NAME = "batch-report.json"
DESIGN_COPY = "batch-design.toml"


def plan_lines(design: Design, finished: list[bool] | None = None) -> list[str]:
    """The expanded design as a table (``lipstim batch DESIGN --dry-run``)."""
    factor_names = list(design.factors)
    rows = [["#", "id", "files", "input", *factor_names] + (["status"] if finished else [])]
    for n, spec in enumerate(design.stimuli, start=1):
        row = [str(n), spec.id, spec.stem + "." + design.video, spec.text]
        row += [show(spec.levels[k]) for k in factor_names]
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
            f"{len(groups(design.stimuli))} render(s): each degraded version is made from the render "
            "of its stimulus"
        )
    if finished is not None:
        lines.append(f"{sum(finished)} finished, {len(finished) - sum(finished)} to render")
    return lines


def finished_flags(design: Design, out_dir: str | Path) -> list[bool]:
    """Which stimuli of ``design`` are finished in ``out_dir`` (read-only; no lock)."""
    from stimuli.designs.pipeline.sidecar import software_versions

    folder = BatchFolder(out_dir)
    keys, _, _ = stimulus_keys(design.stimuli, software_versions())
    return [folder.finished(s.id, k) for s, k in zip(design.stimuli, keys, strict=True)]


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
    """Render ``design`` into ``out_dir`` through the one runner
    (:func:`stimuli.batch.runner.run_specs`); returns the report (also in
    ``batch-report.json``).

    ``workers``: local worker processes (default: the CPU count, at most one per stimulus);
    ``dask``: a scheduler address or ``local:N`` instead; ``force``: render finished stimuli
    again; ``quiet``: no progress bar and no summary; ``on_result(outcome)`` is called after
    each stimulus is stored (benchmarks use it).
    """
    stdout = stdout or sys.stdout
    out_dir = Path(out_dir)
    started_at = datetime.now(UTC).isoformat(timespec="seconds")
    reports = []

    def report(run: Run) -> None:  # still holding the lock, also after an interruption
        hook = "not run (the batch was interrupted)"
        if not run.interrupted:
            hook = "not run (not every stimulus finished)"
            if run.count("failed") == 0 and run.count("interrupted") == 0:
                try:
                    hook = run_trial_list_hook(
                        out_dir, _sidecars(out_dir, design), design.trial_lists
                    )
                except Exception as exc:  # another module's code: report, never lose the report
                    hook = f"failed: {type(exc).__name__}: {' '.join(str(exc).split())}"
        counts = {k: run.count(k) for k in ("rendered", "skipped", "failed", "interrupted")}
        out = {
            "format": REPORT_FORMAT,
            "design": {"file": design.origin, "sha256": design.sha256, "name": design.name},
            "out_dir": str(out_dir.resolve()),
            "backend": run.backend,
            "started": started_at,
            "seconds": run.seconds,
            "counts": counts,
            "renders": run.renders,
            "ok": counts["failed"] == 0
            and counts["interrupted"] == 0
            and not hook.startswith("failed"),
            "trial_lists": hook,
            "stimuli": [{k: _jsonable(v) for k, v in o.items()} for o in run.outcomes],
        }
        write_atomic(out_dir / REPORT_NAME, json.dumps(out, indent=1) + "\n")
        reports.append(out)

    run_specs(
        design.stimuli, out_dir, workers=workers, dask=dask, gl=gl, force=force,
        start_method=start_method, on_result=on_result,
        on_locked=lambda folder: write_atomic(out_dir / DESIGN_COPY, design.raw),
        on_end=report, outcome_extra=_inputs, bar=not quiet,
    )  # fmt: skip
    if not quiet:
        for line in summary_lines(reports[0], design, out_dir):
            print(line, file=stdout)
    return reports[0]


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
