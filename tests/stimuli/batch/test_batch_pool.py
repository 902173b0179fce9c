"""The local process pool: every task gets a result, whatever its worker does."""

from __future__ import annotations

import os
import signal
import time

import pytest

from stimuli.batch.pool import run_pool


def job(task, state):
    """A stand-in task: misbehaves as told, else reports which process ran it."""
    state["calls"] = state.get("calls", 0) + 1
    if task == "segfault":
        os.kill(os.getpid(), signal.SIGSEGV)
    if task == "exit":
        os._exit(3)
    if isinstance(task, tuple) and task[0] == "flaky":  # dies the first time only
        if not os.path.exists(task[1]):
            open(task[1], "w").close()
            os.kill(os.getpid(), signal.SIGSEGV)
        task = "flaky"
    if task == "raise":
        raise RuntimeError("bug in the task function")
    time.sleep(0.05)
    return {
        "ok": True,
        "task": task,
        "pid": os.getpid(),
        "calls": state["calls"],
        "env": os.environ.get("LIPSTIM_TEST_ENV"),
    }


@pytest.mark.parametrize("method", ["spawn", "forkserver"])
def test_each_task_gets_its_result_and_state_is_per_worker(method):
    tasks = [f"t{i}" for i in range(8)]
    results = dict(
        run_pool(job, tasks, workers=2, start_method=method, env={"LIPSTIM_TEST_ENV": "x"})
    )
    assert sorted(results) == list(range(8))
    assert {r["env"] for r in results.values()} == {"x"} and "LIPSTIM_TEST_ENV" not in os.environ
    assert [results[i]["task"] for i in range(8)] == tasks
    pids = {r["pid"] for r in results.values()}
    assert len(pids) == 2 and os.getpid() not in pids
    for pid in pids:  # each worker counts its own calls: state lives in the worker
        calls = sorted(r["calls"] for r in results.values() if r["pid"] == pid)
        assert calls == list(range(1, len(calls) + 1))


def test_crashing_workers_cost_only_their_own_task():
    tasks = ["a", "segfault", "b", "exit", "c", "raise", "d"]
    results = dict(run_pool(job, tasks, workers=2))
    assert sorted(results) == list(range(len(tasks)))
    for i, task in enumerate(tasks):
        if task in ("a", "b", "c", "d"):
            assert results[i]["ok"] and results[i]["task"] == task
        else:
            assert results[i]["ok"] is False and "worker process died" in results[i]["error"]
    assert "SIGSEGV" in results[1]["error"] and "exit code 3" in results[3]["error"]
    assert "2 tries" in results[1]["error"]  # retried once in a fresh worker, then given up


def test_a_worker_that_dies_once_is_replaced_and_the_task_retried(tmp_path):
    tasks = ["a", ("flaky", str(tmp_path / "died-once")), "b"]
    results = dict(run_pool(job, tasks, workers=1))
    assert [results[i]["ok"] for i in range(3)] == [True, True, True]
    assert results[1]["task"] == "flaky" and results[1]["pid"] != results[0]["pid"]
    assert results[1]["worker_crashes"] == 1 and "worker_crashes" not in results[2]
    assert results[2]["pid"] == results[1]["pid"]  # the replacement went on with the rest

    results = dict(run_pool(job, tasks[:1] + [("flaky", str(tmp_path / "again"))], 1, retries=0))
    assert results[1]["ok"] is False and "SIGSEGV" in results[1]["error"]


def test_closing_early_stops_the_workers():
    import psutil

    before = {p.pid for p in psutil.Process().children()}  # e.g. a fork server, kept
    results = run_pool(job, [f"t{i}" for i in range(20)], workers=2)
    next(results)
    children = [p for p in psutil.Process().children() if p.pid not in before]
    assert len(children) == 2
    results.close()
    gone, alive = psutil.wait_procs(children, timeout=10)
    assert not alive
