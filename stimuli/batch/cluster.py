"""Running batch tasks on a Dask distributed cluster (``lipstim batch --dask ADDRESS``).

``ADDRESS`` is a scheduler address (``tcp://10.0.0.5:8786``) or ``local:N``, which starts a
``LocalCluster`` of N single-threaded worker processes on the loopback interface.  Each task
runs :func:`stimuli.batch.worker.render_task` on a worker, which renders into its own
temporary folder and returns the files' bytes; the client writes them.  So workers need
lipstim (the same versions as the client: a worker with other versions fails its tasks with
a message saying which) but no disk shared with the client.

This module imports ``distributed`` and is imported only when ``--dask`` is given.
"""

from __future__ import annotations

import logging
import re
import uuid
from collections.abc import Iterator, Sequence

from distributed import Client, LocalCluster, WorkerPlugin, as_completed, get_worker

from stimuli.batch.worker import Task, render_task, worker_env
from visemes.errors import LipstimError

PLUGIN = "lipstim-state"


class WorkerState(WorkerPlugin):
    """A per-worker cache (loaded faces, software versions) for :func:`render_task`."""

    def setup(self, worker):
        self.state = {}


def render_on_worker(task: Task) -> dict:
    """The Dask task: :func:`render_task` with this worker's cache."""
    plugin = get_worker().plugins.get(PLUGIN)
    state = getattr(plugin, "state", None)
    return render_task(task, state if state is not None else {})


def parse_address(text: str) -> tuple[str, int | str]:
    """``("local", N)`` for ``local:N``, else ``("scheduler", address)``."""
    m = re.fullmatch(r"local:(\d+)", text.strip())
    if m:
        n = int(m.group(1))
        if not 1 <= n <= 512:
            raise LipstimError(f"--dask {text}: N must be 1..512 worker processes")
        return "local", n
    if text.startswith("local"):
        raise LipstimError(f"--dask {text}: write local:N, e.g. local:2")
    if not re.fullmatch(r"([a-z]+://)?[^\s/]+:\d+", text.strip()):
        raise LipstimError(
            f"--dask {text!r} is not a scheduler address; write e.g. tcp://10.0.0.5:8786 or local:4"
        )
    return "scheduler", text.strip()


def dask_results(tasks: Sequence[Task], address: str) -> Iterator[tuple[int, dict]]:
    """Run every task on the cluster; yields ``(index, result)`` as tasks finish."""
    kind, where = parse_address(address)
    cluster = None
    try:
        if kind == "local":
            cluster = LocalCluster(
                n_workers=int(where),
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
                silence_logs=logging.ERROR,
                env=worker_env(int(where)),
            )
            client = Client(cluster)
        else:
            try:
                client = Client(where, timeout="20s")
            except (OSError, TimeoutError) as exc:
                raise LipstimError(
                    f"cannot reach the Dask scheduler at {where} ({exc}); start one with "
                    "'dask scheduler' and workers with 'dask worker ADDRESS', or use --dask local:N"
                ) from None
        with client:
            client.register_plugin(WorkerState(), name=PLUGIN)
            run = uuid.uuid4().hex[:8]
            futures = {
                client.submit(render_on_worker, task, key=f"lipstim-{task.id}-{run}", pure=False): i
                for i, task in enumerate(tasks)
            }
            for future in as_completed(futures):
                try:
                    result = future.result()
                except Exception as exc:  # KilledWorker, lost connections ...
                    result = {
                        "ok": False,
                        "id": tasks[futures[future]].id,
                        "error": f"Dask: {type(exc).__name__}: {' '.join(str(exc).split())}",
                    }
                future.release()
                yield futures[future], result
    finally:
        if cluster is not None:
            cluster.close()
