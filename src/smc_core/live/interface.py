"""`Run`: what a view may do with a live run, in-process (`LiveRun`) or in a worker (`RemoteRun`)."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from ..log import RunLog
from .commands import Command
from .snapshots import LiveEvent, LiveSnapshot


class Run(Protocol):
    """Commands in, snapshots and events out, and the few calls that answer. Thread-safe."""

    def start(self) -> Run:
        """Start it (the simulation thread, or its place in a worker); returns itself."""
        ...

    def stop(self, timeout: float = 5.0) -> None:
        """End it."""
        ...

    @property
    def alive(self) -> bool:
        """Whether it was started and not stopped."""
        ...

    def submit(self, command: Command) -> None:
        """Queue a command (never blocks on the simulation, never raises for a bad value)."""
        ...

    def snapshot(self) -> LiveSnapshot | None:
        """The latest published state (None until the first)."""
        ...

    def wait_published(self, after: int, timeout: float) -> None:
        """Return once a snapshot newer than seq `after` is published, or after `timeout` [s]."""
        ...

    def events(self) -> list[LiveEvent]:
        """Events since the last call, oldest first."""
        ...

    def export_logs(self) -> list[RunLog]:
        """A copy of each running controller's log."""
        ...

    def export_csv(self) -> dict[str, str]:
        """Each running controller's log as CSV text (the columns of `smc-sim run`), by name."""
        ...

    def detail_windows(self, t0: float, t1: float, points: int) -> dict[str, dict[str, np.ndarray]]:
        """Each running controller's log between t0 and t1 [s], envelope-decimated, by name."""
        ...
