"""Worker processes: how many the machine gives this process (`cores`), and workers that end with
their parent, whatever signal ended it.

A `ProcessPoolExecutor`'s workers outlive a parent that was killed (SIGKILL, or SIGTERM without a
handler): they are reparented and sit idle, or finish a long chunk, holding memory. Passed as the
pool's `initializer`, `exit_with_parent` starts a daemon thread in each worker that notices the
parent is gone (its parent pid changes) within `POLL` seconds and ends the worker. Given a
multiprocessing Event (`initargs=(stop,)`), it also ends the worker within `POLL` seconds of the
parent setting it: a job that is abandoned (its page closed) stops at once, mid-chunk, instead of
finishing what it had started.
"""

from __future__ import annotations

import os
import threading
import time
from typing import Any

POLL = 0.5  # [s] how often a worker checks that its parent is alive


def cores() -> int:
    """The cores this process may run on, at least 1: its CPU affinity where the system keeps one
    (`taskset`, a container's cpuset), else every core. `os.cpu_count()` counts the machine's:
    one worker per core on a server pinned to one of two cores would be two on one."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # (macOS and Windows keep no affinity set)
        return max(1, os.cpu_count() or 1)


def exit_with_parent(stop: Any = None) -> None:
    """Initializer for pool workers: end this process soon after its parent ends, or sets `stop`
    (a multiprocessing Event of the pool's context)."""
    parent = os.getppid()

    def watch() -> None:
        while os.getppid() == parent and not (stop is not None and stop.is_set()):
            time.sleep(POLL)
        os._exit(1)  # no cleanup to run: nobody wants the result any more

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()
