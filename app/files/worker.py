"""Export PNG and Record in a worker process: building a file never holds the live run's interpreter.

Drawing the plot window at every step takes a second or two of CPU in matplotlib, which holds the
interpreter's lock for most of it: on the server's own threads two pages exporting back to back
stalled the presenter's run (real-time factor 0.02-0.37 in bursts), and matplotlib's memory stayed
with the server (485 -> 724 MB over 30 PNGs). So the PNG is drawn in one spawned worker process,
shared by every page and view of this server, which draws one at a time and is replaced after
`TASKS_PER_WORKER` drawings (giving its memory back). The pages' own limits stay as they are
(one file at a time per page, MAX_BUILDS over all pages). Record's zip (`bundle`) is built there too:
its CSV text and the arms' recording, a viser server with the arm's meshes, held the interpreter
for a second or more and left their memory with the server.
"""

from __future__ import annotations

import multiprocessing
import sys
import threading
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from typing import Any, TypeVar

from smc_core import RunLog
from smc_core.workers import exit_with_parent

T = TypeVar("T")

TASKS_PER_WORKER = 20
"""Files built before the worker process is replaced (matplotlib's caches go with it)."""
TIMEOUT = 120.0
"""Longest a file may take to build [s]."""

_lock = threading.Lock()
_pool: ProcessPoolExecutor | None = None


def window_png(logs: list[RunLog], t0: float, t1: float, dt: float, title: str) -> bytes:
    """`smc_core.figures.window_figure`, drawn in the worker process."""
    from smc_core.figures import window_figure

    return build(window_figure, logs, t0, t1, dt, title=title)


def build(function: Callable[..., T], *args: Any, **kwargs: Any) -> T:
    """`function(*args, **kwargs)` in the worker process (a module-level function, picklable
    arguments), waiting at most TIMEOUT for it; its exception is raised here."""
    global _pool
    with _lock:
        if _pool is None:
            # Replaced after TASKS_PER_WORKER files where Python can (3.11 and later).
            renew: dict[str, Any] = (
                {"max_tasks_per_child": TASKS_PER_WORKER} if sys.version_info >= (3, 11) else {}
            )
            _pool = ProcessPoolExecutor(
                max_workers=1,
                mp_context=multiprocessing.get_context("spawn"),  # (the server's threads are not forked)
                initializer=exit_with_parent,  # (a server that is killed takes it along)
                **renew,
            )
        pool = _pool
    return pool.submit(function, *args, **kwargs).result(timeout=TIMEOUT)


def shutdown() -> None:
    """End the worker process (the server is stopping)."""
    global _pool
    with _lock:
        pool, _pool = _pool, None
    if pool is not None:
        pool.shutdown(wait=False, cancel_futures=True)
