"""A local pool of worker processes that survives failing and crashing tasks.

Each worker is a fresh interpreter (``spawn`` by default, or ``forkserver``), so each creates
its own OpenGL context and PyOpenGL binds its platform once per process.  The parent hands
each worker one task at a time over its own pipe, so it always knows which task a worker
holds: a worker that dies (a segfault in a driver, the OOM killer) costs only that task.  It
is tried once more in a fresh worker, and reported as failed if that one dies too.  Workers die with the parent
(``PR_SET_PDEATHSIG`` on Linux, and end of file on their pipe elsewhere), so killing a batch
with SIGKILL leaves no orphan rendering on.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import sys
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from multiprocessing.connection import wait

START_METHODS = ("spawn", "forkserver")


def _die_with_parent(parent_pid: int) -> None:
    """Ask Linux to SIGKILL this worker when the batch process dies.

    Only where the batch process is our parent (``spawn``; a ``forkserver`` worker's parent
    is the fork server).  Elsewhere, and if the parent died before this call, the worker
    ends at the end of file on its pipe instead.
    """
    if sys.platform.startswith("linux") and os.getppid() == parent_pid:
        with contextlib.suppress(Exception):
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG


def _worker_main(fn: Callable, conn, parent_pid: int, env: dict[str, str]) -> None:
    """Worker loop: receive a task, run ``fn(task, state)``, send the result; None ends it."""
    _die_with_parent(parent_pid)
    os.environ.update(env)  # before any task loads a library that reads it
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    state: dict = {}
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        result = fn(task, state)
        try:
            conn.send(result)
        except OSError:
            return


@dataclass
class _Slot:
    process: multiprocessing.process.BaseProcess
    conn: object
    index: int | None = None  # the task this worker holds


def _crash(code: int | None, attempts: int) -> dict:
    if code is not None and code < 0:
        try:
            how = f"killed by {signal.Signals(-code).name}"
        except ValueError:
            how = f"killed by signal {-code}"
    else:
        how = f"exit code {code}"
    tries = f", {attempts} tries" if attempts > 1 else ""
    return {
        "ok": False,
        "error": f"the worker process died ({how}{tries}) while rendering this stimulus",
    }


def run_pool(
    fn: Callable[[object, dict], dict],
    tasks: Sequence,
    workers: int,
    start_method: str = "spawn",
    env: dict[str, str] | None = None,
    retries: int = 1,
) -> Iterator[tuple[int, dict]]:
    """Run ``fn(task, state)`` for every task in ``workers`` processes.

    ``env`` is set in each worker's environment before its first task.  A task whose worker
    process dies is run again in a fresh process, up to ``retries`` times (a crash in a
    driver can be transient; a task's own errors are results, never retried).
    Yields ``(index, result)`` as tasks finish, in completion order.  ``fn`` must be a
    module-level function (it is pickled by name) that returns a picklable dict; ``state`` is
    a dict private to each worker process, for caches.  A task whose worker dies yields
    ``{"ok": False, "error": ...}``.  Closing the iterator early terminates the workers.
    """
    if start_method not in START_METHODS:
        raise ValueError(f"start_method must be one of {START_METHODS}")
    if not tasks:
        return
    ctx = multiprocessing.get_context(start_method)
    pending = deque(range(len(tasks)))
    slots: list[_Slot] = []
    crashes: dict[int, int] = {}

    def start() -> _Slot:
        parent_end, child_end = ctx.Pipe()
        process = ctx.Process(
            target=_worker_main,
            args=(fn, child_end, os.getpid(), dict(env or {})),
            daemon=True,
            name="lipstim-worker",
        )
        process.start()
        child_end.close()
        return _Slot(process, parent_end)

    def feed(slot: _Slot) -> None:
        slot.index = pending.popleft() if pending else None
        if slot.index is not None:
            slot.conn.send(tasks[slot.index])

    finished = False
    try:
        for _ in range(max(1, min(workers, len(tasks)))):
            slots.append(start())
            feed(slots[-1])
        while any(s.index is not None for s in slots):
            busy = [s for s in slots if s.index is not None]
            wait([s.conn for s in busy] + [s.process.sentinel for s in busy])
            for slot in busy:
                result = None
                if slot.conn.poll():
                    try:
                        result = slot.conn.recv()
                    except (EOFError, OSError):
                        result = None
                elif slot.process.is_alive():
                    continue
                index = slot.index
                if result is None:  # the worker died holding this task
                    slot.process.join()
                    crashes[index] = crashes.get(index, 0) + 1
                    result = _crash(slot.process.exitcode, crashes[index])
                    slot.conn.close()
                    slots.remove(slot)
                    if crashes[index] <= retries:
                        pending.appendleft(index)  # once more, in a fresh process
                        result = None
                    slot = start() if pending else None
                    if slot is not None:
                        slots.append(slot)
                if result is not None:
                    if crashes.get(index) and result.get("ok"):
                        result = {**result, "worker_crashes": crashes[index]}
                    yield index, result
                if slot is not None:
                    feed(slot)
        finished = True
    finally:
        for slot in slots:
            if finished:
                with contextlib.suppress(OSError):
                    slot.conn.send(None)
            else:
                slot.process.terminate()
        for slot in slots:
            slot.process.join(timeout=10)
            if slot.process.is_alive():
                slot.process.kill()
                slot.process.join()
            slot.conn.close()
