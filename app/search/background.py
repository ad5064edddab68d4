"""One background job at a time for a tab (the landscape, the search), in a thread of the server,
with its simulations in a worker process that ends with the page.

The worker is spawned (the server's threads are not forked) and watches an Event: `close` (the
page or the server is closing) sets it, which ends the worker at once, mid-chunk, and refuses a
start that arrives afterwards (a click can be delivered while the page is closing).
"""

from __future__ import annotations

import multiprocessing
import threading
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from smc_core.workers import exit_with_parent

from ..part import Part

_SPAWN = multiprocessing.get_context("spawn")


def _warm_up() -> None:
    """In the worker: numba and the compiled laws, before the first chunk arrives."""
    from smc_core import batch_laws

    batch_laws.warm_up()  # (the single run's laws first, then the batch's)


class BackgroundJob:
    """A tab's job: started from a click, cancelled by a button, ended with the page."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.cancel = threading.Event()
        """Set by the tab's Cancel button (and by `close`): the job ends at its next check."""
        self.closed = False
        """True once the page has gone: its widgets are gone too, and no job starts."""
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._stop: Any = None  # the running job's multiprocessing Event: its worker ends

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def start(self, prepare: Callable[[], tuple | None], work: Callable[..., None]) -> bool:
        """Unless a job runs or the page has gone: `prepare()` (under the lock; it checks the
        widgets, returns work's arguments or None to refuse), then `work(*args, stop)` in a thread,
        where `stop` is for `pool`. Returns whether it started."""
        with self._lock:
            if self.closed or self.running:
                return False
            # Cleared before `prepare`, which enables the Cancel button: a click on it that comes at
            # once (while the rest of `prepare` runs) must stop this job, not be cleared after.
            self.cancel.clear()
            args = prepare()
            if args is None:
                return False
            self._stop = _SPAWN.Event()
            self._thread = threading.Thread(
                target=work, args=(*args, self._stop), name=self.name, daemon=True
            )
            self._thread.start()
            return True

    @staticmethod
    def pool(stop: Any) -> ProcessPoolExecutor:
        """The job's worker process: spawned, ended at once when `stop` is set (or this process ends).
        It starts now, and loads the laws (about a second), while the caller does its first part."""
        pool = ProcessPoolExecutor(
            max_workers=1, mp_context=_SPAWN, initializer=exit_with_parent, initargs=(stop,)
        )
        pool.submit(_warm_up)
        return pool

    def close(self, timeout: float = 10.0) -> None:
        """End a running job and its worker at once, and wait for it; no job starts afterwards."""
        with self._lock:
            self.closed = True
            self.cancel.set()
            if self._stop is not None:
                self._stop.set()
        self.wait(timeout)

    def wait(self, timeout: float | None = None) -> None:
        """Block until the current job (if any) ends (one being started is waited for too: its
        thread is set under the lock that `start` holds)."""
        with self._lock:
            thread = self._thread
        if thread is not None:
            thread.join(timeout)


class SearchTab(Part):
    """A tab whose button runs one background job over the live run's settings (the landscape, the
    tuning search): the controls it reads, the arm it runs on, its job and the points it found."""

    def __init__(self, server: Any, controls: Any, model: Any, job: str) -> None:
        self._server = server
        self._controls = controls
        self.model = model
        """The arm the job runs on (replaced when the robot changes)."""
        self._jobs = BackgroundJob(job)
        self._points: dict[str, dict[str, float]] = {}
        """The found points a menu lists, by their entry: the gains each loads."""

    point: Any
    """The menu of the found points (each subclass builds it)."""
    status: Any
    """The tab's line of text: what the job is doing, or what it found."""
    _report = ""
    """What the last finished job found (a loaded point's line stands above it)."""

    def _load(self) -> None:
        """Load the chosen point into the live run as a before and after (`load_point_compared`)."""
        from ..controls.panel import load_point_compared

        point = self._points.get(self.point.value)
        if point is None:
            return
        done = load_point_compared(self._controls, point)  # pin, load, run again to the same instant
        if done:
            self.status.content = f"**{self.point.value}**: {done}.\n\n" + self._report

    def robot_changed(self, model: Any) -> None:
        self.model = model.copy()

    def close(self) -> None:
        """End a running job and its worker process at once, and wait for it (the page or the
        dashboard is closing); no job starts afterwards."""
        self._jobs.close()

    def wait(self, timeout: float | None = None) -> None:
        """Block until the current job (if any) ends."""
        self._jobs.wait(timeout)
