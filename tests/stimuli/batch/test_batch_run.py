"""Whole batches for real: the lipstim command, real renders, real workers, real Dask.

Tiny stimuli (64x48) keep it fast.  Expectations come from the files themselves (their
sha256, their sidecars, an uninterrupted run), never from copied output.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from conftest import ROOT, probe, run_lipstim

pytestmark = [pytest.mark.slow, pytest.mark.render]

DESIGN = """
[experiment]
name = "tiny"
[factors]
consonant = ["b", "m"]
view = ["front", "mouth"]
[settings]
size = [64, 48]
[naming]
folder = "{view}"
[outputs]
frames = true
"""
IDS = ["aba_front", "aba_mouth", "ama_front", "ama_mouth"]
FRONT_ONLY = DESIGN + '\n[[exclude]]\nview = "mouth"\n'


def design_file(tmp_path: Path, text: str = DESIGN, name: str = "tiny.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


SET_LEVEL = ("batch-report.json", "batch-design.toml", "conditions.csv", "timeline.json",
             "stimuli.csv")  # fmt: skip


def stimulus_files(out: Path) -> dict[str, bytes]:
    """Every stimulus file of the set (not the batch's own report, design copy, lock, markers,
    nor the set-level trial lists, which change whenever the set does)."""
    return {
        p.relative_to(out).as_posix(): p.read_bytes()
        for p in sorted(out.rglob("*"))
        if p.is_file()
        and ".lipstim-batch" not in p.parts
        and "lists" not in p.relative_to(out).parts[:1]
        and p.name not in SET_LEVEL
    }


def stats(out: Path, names) -> dict[str, tuple]:
    out_stats = {}
    for name in names:
        st = (out / name).stat()
        out_stats[name] = (
            st.st_ino,
            st.st_mtime_ns,
            hashlib.sha256((out / name).read_bytes()).hexdigest(),
        )
    return out_stats


def report(out: Path) -> dict:
    return json.loads((out / "batch-report.json").read_text())


def statuses(out: Path) -> dict[str, str]:
    return {o["id"]: o["status"] for o in report(out)["stimuli"]}


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    base = tmp_path_factory.mktemp("local")
    out = base / "out"
    proc = run_lipstim("batch", design_file(base), "-o", out, "--workers", "2")
    assert proc.returncode == 0, proc.stderr
    return out, proc


def test_a_local_run_writes_the_whole_set(local):
    out, proc = local
    files = stimulus_files(out)
    r = report(out)
    assert r["ok"] and r["counts"] == {"rendered": 4, "skipped": 0, "failed": 0, "interrupted": 0}
    assert r["backend"] == {"kind": "local", "workers": 2}
    assert len({o["worker"]["pid"] for o in r["stimuli"]}) == 2
    for sid in IDS:
        view = sid.split("_")[1]
        sidecar = json.loads(files[f"{view}/{sid}.json"])
        assert sidecar["render"]["view"] == view
        assert (sidecar["render"]["width"], sidecar["render"]["height"]) == (64, 48)
        assert sidecar["input"] == ("a/b/a" if sid.startswith("aba") else "a/m/a")
        for name, digest in sidecar["sha256"].items():
            assert hashlib.sha256(files[f"{view}/{name}"]).hexdigest() == digest
        frames = [n for n in files if n.startswith(f"{view}/{sid}_frames/")]
        assert len(frames) == sidecar["frame_count"]
    info = probe(out / "mouth" / "ama_mouth.mp4")
    sidecar = json.loads(files["mouth/ama_mouth.json"])
    assert info["decoded_frames"] == sidecar["frame_count"] and info["width"] == 64
    # the view factor changed the pictures, not only the names
    assert files["front/aba_front.mp4"] != files["mouth/aba_mouth.mp4"]
    assert "rendered      4" in proc.stdout and "batch-report.json" in proc.stdout
    assert not [p for p in out.rglob("*") if ".partial-" in p.name]


def test_a_second_run_skips_everything_and_rewrites_nothing(local, tmp_path):
    out, _ = local
    before = stats(out, stimulus_files(out))
    proc = run_lipstim("batch", design_file(tmp_path), "-o", out)
    assert proc.returncode == 0, proc.stderr
    assert set(statuses(out).values()) == {"skipped"}
    assert stats(out, before) == before


def test_dask_local_cluster_writes_the_same_bytes(local, tmp_path):
    out, _ = local
    out2 = tmp_path / "dask"
    proc = run_lipstim("batch", design_file(tmp_path), "-o", out2, "--dask", "local:2")
    assert proc.returncode == 0, proc.stderr
    assert report(out2)["backend"] == {"kind": "dask", "address": "local:2"}
    assert stimulus_files(out2) == stimulus_files(out)


def test_an_external_scheduler_and_worker_on_loopback(local, tmp_path):
    out, _ = local
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    env.pop("PYOPENGL_PLATFORM", None)
    scheduler_file = tmp_path / "scheduler.json"
    started = []
    try:
        started.append(
            subprocess.Popen(
                [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                 "--port", "0", "--no-dashboard", "--scheduler-file", str(scheduler_file)],
                env=env, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            )
        )  # fmt: skip
        deadline = time.monotonic() + 60
        while not scheduler_file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(scheduler_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        started.append(
            subprocess.Popen(
                [sys.executable, "-m", "distributed.cli.dask_worker", address, "--host",
                 "127.0.0.1", "--nworkers", "1", "--nthreads", "1", "--no-dashboard",
                 "--local-directory", str(tmp_path / "worker")],
                env=env, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            )
        )  # fmt: skip
        out2 = tmp_path / "remote"
        proc = run_lipstim(
            "batch", design_file(tmp_path, FRONT_ONLY), "-o", out2, "--dask", address
        )
        assert proc.returncode == 0, proc.stderr
        # the stimuli (the set-level trial lists differ: this design has half the stimuli)
        got = {k: v for k, v in stimulus_files(out2).items() if k.startswith("front/")}
        assert sorted(statuses(out2)) == ["aba_front", "ama_front"]
        assert got and got == {
            k: v for k, v in stimulus_files(out).items() if k.startswith("front/")
        }
        # the worker's own scratch space holds nothing of the stimuli afterwards
        assert not [p for p in (tmp_path / "worker").rglob("*.mp4")]
    finally:
        for p in reversed(started):
            p.terminate()
        for p in started:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def test_a_killed_batch_resumes_without_redoing_or_leaving_partial_files(local, tmp_path):
    out_ref, _ = local
    out = tmp_path / "killed"
    design = design_file(tmp_path)
    env = {k: v for k, v in os.environ.items() if k != "PYOPENGL_PLATFORM"}
    batch = subprocess.Popen(
        [sys.executable, "-m", "stimuli", "batch", str(design), "-o", str(out), "--workers", "1"],
        cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    done = out / ".lipstim-batch" / "done"
    workers = []
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and batch.poll() is None:
        if not workers:
            workers = psutil.Process(batch.pid).children()
        if done.is_dir() and any(p.suffix == ".json" for p in done.iterdir()):
            break
        time.sleep(0.02)
    assert batch.poll() is None, "the batch ended before it could be killed"
    os.kill(batch.pid, signal.SIGKILL)
    batch.wait()
    _, alive = psutil.wait_procs(workers, timeout=10)
    assert workers and not alive  # its workers died with it

    markers = {p.stem: json.loads(p.read_text()) for p in done.glob("*.json")}
    assert 1 <= len(markers) < 4
    finished = [name for m in markers.values() for name in m["files"]]
    before = stats(out, finished)

    proc = run_lipstim("batch", design, "-o", out, "--workers", "2")
    assert proc.returncode == 0, proc.stderr
    st = statuses(out)
    assert {k for k, v in st.items() if v == "skipped"} == set(markers)
    assert {k for k, v in st.items() if v == "rendered"} == set(IDS) - set(markers)
    assert stats(out, finished) == before  # no finished file was rewritten
    every = [p for p in out.rglob("*")]
    assert not [p for p in every if ".partial-" in p.name]
    assert not (out / ".lipstim-batch" / "staging").exists() or not any(
        (out / ".lipstim-batch" / "staging").iterdir()
    )
    # the resumed set is the uninterrupted set, byte for byte
    assert stimulus_files(out) == stimulus_files(out_ref)


def test_a_failing_stimulus_does_not_stop_the_others(local, tmp_path):
    out_ref, _ = local
    out = tmp_path / "fail"
    blocker = out / "front" / "ama_front.mp4"
    blocker.mkdir(parents=True)  # a folder where a video must go: writing it fails
    (blocker / "keep").write_text("x")
    design = design_file(tmp_path, FRONT_ONLY)
    proc = run_lipstim("batch", design, "-o", out, "--workers", "2")
    assert proc.returncode == 1
    assert "ama_front" in proc.stderr and "Traceback" not in proc.stderr
    r = report(out)
    assert statuses(out) == {"aba_front": "rendered", "ama_front": "failed"}
    assert r["ok"] is False and r["trial_lists"].startswith("not run")
    failed = next(o for o in r["stimuli"] if o["id"] == "ama_front")
    assert "ama_front.mp4" in failed["error"]
    assert "failed        1" in proc.stdout
    assert (out / "front" / "aba_front.mp4").read_bytes() == (
        out_ref / "front" / "aba_front.mp4"
    ).read_bytes()

    shutil.rmtree(blocker)
    proc = run_lipstim("batch", design, "-o", out, "--workers", "2")
    assert proc.returncode == 0, proc.stderr
    assert statuses(out) == {"aba_front": "skipped", "ama_front": "rendered"}


def test_changed_or_damaged_stimuli_are_rendered_again_and_only_those(local, tmp_path):
    out_ref, _ = local
    out = tmp_path / "changed"
    shutil.copytree(out_ref, out)
    (out / "mouth" / "aba_mouth.tracks.csv").write_text("damaged\n")
    more = (
        DESIGN.replace('["b", "m"]', '["b", "m", "d"]')
        + '[[exclude]]\nconsonant = "d"\nview = "mouth"\n'
    )
    keep = [n for n in stimulus_files(out) if not n.startswith("mouth/aba_mouth")]
    before = stats(out, keep)
    proc = run_lipstim("batch", design_file(tmp_path, more), "-o", out, "--workers", "2")
    assert proc.returncode == 0, proc.stderr
    st = statuses(out)
    assert {k for k, v in st.items() if v == "rendered"} == {"aba_mouth", "ada_front"}
    assert {k for k, v in st.items() if v == "skipped"} == {"aba_front", "ama_front", "ama_mouth"}
    assert stats(out, keep) == before
    files = stimulus_files(out)
    assert (
        files["mouth/aba_mouth.tracks.csv"] == (out_ref / "mouth/aba_mouth.tracks.csv").read_bytes()
    )
    assert "front/ada_front.mp4" in files


def test_a_second_run_into_a_busy_folder_is_refused(tmp_path):
    from stimuli.batch.folder import BatchFolder

    out = tmp_path / "busy"
    with BatchFolder(out).lock():
        proc = run_lipstim("batch", design_file(tmp_path), "-o", out)
    assert proc.returncode == 1
    assert f"pid {os.getpid()}" in proc.stderr and "another lipstim batch" in proc.stderr
    assert not (out / "front").exists()


HOOK_CALLS = []


def write_trial_lists(out_dir, sidecars, **options):
    """A stand-in trial-list writer for the hook test."""
    HOOK_CALLS.append((Path(out_dir), sidecars, options))


def test_the_trial_list_hook_gets_every_sidecar_after_a_finished_batch(
    local, tmp_path, monkeypatch
):
    import stimuli.batch.hooks as hooks
    from stimuli.batch.design import load_design
    from stimuli.batch.run import run_batch

    out_ref, _ = local
    out = tmp_path / "hooked"
    shutil.copytree(out_ref, out)
    monkeypatch.setattr(hooks, "HOOK_MODULE", __name__)
    monkeypatch.setattr(hooks, "HOOK_FUNCTION", "write_trial_lists")
    HOOK_CALLS.clear()
    text = DESIGN.replace("frames = true", 'frames = true\ntrial_lists = { format = "csv" }')
    r = run_batch(load_design(design_file(tmp_path, text)), out, quiet=True)
    assert r["ok"] and r["trial_lists"] == "written" and r["counts"]["skipped"] == 4
    ((where, sidecars, options),) = HOOK_CALLS
    assert where == out and options == {"format": "csv"}
    assert [s["batch"]["id"] for s in sidecars] == IDS
    first = sidecars[0]
    assert first["batch"]["levels"] == {"consonant": "b", "view": "front"}
    assert first["input"] == "a/b/a" and "front/aba_front.mp4" in first["batch"]["files"]


def broken_trial_lists(out_dir, sidecars, **options):
    raise KeyError("no such column")


def test_a_failing_trial_list_writer_is_reported_and_fails_the_run(local, tmp_path, monkeypatch):
    import stimuli.batch.hooks as hooks
    from stimuli.batch.design import load_design
    from stimuli.batch.run import run_batch

    out_ref, _ = local
    out = tmp_path / "hook-fails"
    shutil.copytree(out_ref, out)
    monkeypatch.setattr(hooks, "HOOK_MODULE", __name__)
    monkeypatch.setattr(hooks, "HOOK_FUNCTION", "broken_trial_lists")
    r = run_batch(load_design(design_file(tmp_path)), out, quiet=True)
    assert r["ok"] is False and r["counts"]["skipped"] == 4
    assert r["trial_lists"].startswith("failed: KeyError") and "no such column" in r["trial_lists"]
    assert report(out)["trial_lists"] == r["trial_lists"]


def test_a_finished_batch_writes_trial_lists_that_reference_its_videos(local):
    import csv

    out, _ = local
    rows = list(csv.DictReader((out / "conditions.csv").open(encoding="utf-8")))
    assert len(rows) == len([p for p in out.rglob("*.mp4") if ".lipstim-batch" not in p.parts])
    assert all((out / r["stimulus"]).is_file() for r in rows)
    timeline = json.loads((out / "timeline.json").read_text())
    assert timeline["preload"]["video"] == sorted(r["stimulus"] for r in rows)
    assert [t["stimulus"] for t in timeline["timeline"]] == [[r["stimulus"]] for r in rows]
