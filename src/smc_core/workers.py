"""Worker processes that end with their parent, whatever signal ended it.

A `ProcessPoolExecutor`'s workers outlive a parent that was killed (SIGKILL, or SIGTERM without a
handler): they are reparented and sit idle, or finish a long chunk, holding memory. Passed as the
pool's `initializer`, `exit_with_parent` starts a daemon thread in each worker that notices the
parent is gone (its parent pid changes) within `POLL` seconds and ends the worker.
"""

from __future__ import annotations

import os
import threading
import time

POLL = 0.5  # [s] how often a worker checks that its parent is alive


def exit_with_parent() -> None:
    """Initializer for pool workers: end this process soon after its parent ends."""
    parent = os.getppid()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(POLL)
        os._exit(1)  # no cleanup to run: the parent that wanted the result is gone

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()
