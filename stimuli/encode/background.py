"""Work done beside the render loop: a thread that takes items from a bounded queue.

The render loop hands each frame to a :class:`Background` worker and goes on to the next
frame; the worker does the blocking part (a pipe write to ffmpeg, an image file write), whose
system calls release the GIL, so on a 2-core machine the copy and the encode overlap the next
frame's rendering.  The bound keeps memory flat when the worker is slower than the renderer.
An exception in the worker is raised in the caller at its next :meth:`put` or at
:meth:`close`.
"""

from __future__ import annotations

import contextlib
import queue
import threading
from collections.abc import Callable

_STOP = object()


class Background:
    """Run ``work(item)`` for each :meth:`put` item, in order, on one thread.

    Parameters
    ----------
    work : called with each item.
    depth : how many items may wait (the producer blocks beyond that).
    name : the thread's name (for debugging).
    """

    def __init__(self, work: Callable[[object], None], depth: int = 4, name: str = "lipstim-io"):
        self._work = work
        self._queue: queue.Queue = queue.Queue(maxsize=max(1, depth))
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while True:
            item = self._queue.get()
            if item is _STOP:
                return
            if self._error is None:
                try:
                    self._work(item)
                except BaseException as exc:  # handed to the producer, never lost
                    self._error = exc

    def _raise(self) -> None:
        if self._error is not None:
            error, self._error = self._error, None
            raise error

    def put(self, item) -> None:
        """Queue one item (blocks while the queue is full)."""
        self._raise()
        self._queue.put(item)

    def close(self) -> None:
        """Finish every queued item, stop the thread, raise the worker's error if any."""
        if self._thread.is_alive():
            self._queue.put(_STOP)
            self._thread.join()
        self._raise()

    def abandon(self) -> None:
        """Stop without raising (used when the caller is already failing)."""
        with contextlib.suppress(BaseException):  # the caller's own error is the one to report
            self.close()
