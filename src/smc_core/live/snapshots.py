"""What a live run publishes: frozen snapshots (latest wins) and events (ordered, never dropped)."""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np

from ..metrics import LiveMetrics
from ..model import RobotModel
from ..simulation import Snapshot
from .commands import LiveSettings

Status = Literal["preparing", "running", "paused", "finished", "diverged", "error"]


class RunView(NamedTuple):
    """One controller's part of a snapshot."""

    name: str
    """Controller short name."""
    state: Snapshot
    """Its latest step."""
    ee: tuple[float, float, float]
    """End-effector position [m]."""
    ee_des: tuple[float, float, float]
    """Target point on the path [m]."""
    window: dict[str, np.ndarray]
    """The last plot_window seconds, envelope-decimated for plotting: t, delta, delta_hat, tau,
    error (|q - q_des|) and estimation_error (|delta - delta_hat|)."""
    metrics: LiveMetrics
    """Over the metrics window: rms_error_joint [rad], torque_tv_per_s [N m/s], rms_estimation_error
    [rad/s^2], switch_rate (sign changes of s per second) [1/s], max_abs_s [rad/s]; and reach_time
    over the run so far [s]."""
    phase: dict[str, np.ndarray]
    """The phase-plane trail over the plot window, oldest first and ending at the shown instant:
    t [s], e = q - q_des [rad] and e_dot = v - v_des [rad/s], (m, n) each."""
    tau_ext: tuple[float, ...]
    """The external torque (a kick or a push) of the shown step [N m]."""
    push_force: tuple[float, float, float]
    """The push's spring force on the end effector [N] (zero without one)."""
    pinned: dict[str, np.ndarray] | None
    """The pinned run's window on this window's instants (nan where it has none), if one is pinned."""
    pinned_metrics: LiveMetrics
    """The pinned run's metrics over the same stretch of time."""
    ee_trail: np.ndarray | None
    """While scrubbing: the end effector's last seconds up to the shown instant, (m, 3) [m]."""


@dataclass(frozen=True)
class LiveSnapshot:
    """Everything a view shows, as of one instant of the simulation thread."""

    seq: int
    """Increases with every publication."""
    status: Status
    message: str
    """A sentence for the status line (why it paused, diverged, ...)."""
    settings: LiveSettings
    playing: bool
    """Whether the user wants it to run (it may still be paused by a divergence)."""
    t: float
    """The instant shown [s]: how far the run has got, or an earlier one while scrubbing."""
    rtf: float
    """Measured real-time factor over the last second [-]."""
    runs: tuple[RunView, ...]
    path: np.ndarray
    """The desired end-effector path over the whole run, (M, 3) [m], for drawing."""
    robot: str
    """Which arm: the URDF path and the locked joints (changes when the robot does)."""
    joint_names: tuple[str, ...]
    """The simulated joints, in the order of every joint vector here."""
    t_end: float = 0.0
    """How far the run has got [s] (t is less while scrubbing)."""
    scrubbing: bool = False
    """Whether a past instant is shown (paused, after a Seek)."""
    pinned_at: float | None = None
    """How long the pinned run had run when pinned [s], or None when none is pinned."""
    published: float = 0.0
    """When it was published, on `time.monotonic()`'s clock [s]: one clock for every process of a
    machine, so that a worker's snapshots compare with the server's (how stale a snapshot is, and a
    real-time factor that its delivery does not blur)."""


def robot_key(model: RobotModel) -> str:
    """Names an arm (its URDF, locked joints and end-effector frame) in snapshots, so that a view
    sees when it changes (the drawn grab handle hangs from the end effector's frame)."""
    return f"{model.path}{sorted(model.lock.items())} {model.ee_frame}"


class LiveEvent(NamedTuple):
    """Something every viewer should be told once (ordered, never dropped)."""

    kind: Literal["diverged", "error", "info"]
    message: str


def drained(events: deque[LiveEvent]) -> list[LiveEvent]:
    """The events queued, oldest first, taken out of the queue (another thread may append meanwhile)."""
    out = []
    while events:
        out.append(events.popleft())
    return out


class Publications:
    """Lets threads wait for a run's next snapshot: a view draws each one as it comes, instead of
    on a clock of its own that beats against the run's (which drew some twice and skipped others)."""

    def __init__(self) -> None:
        self._new = threading.Condition()
        self._count = 0

    def announce(self) -> None:
        """A snapshot was published (call after it is in place)."""
        with self._new:
            self._count += 1
            self._new.notify_all()

    @property
    def count(self) -> int:
        """Publications announced so far (several runs may announce to one `Publications`)."""
        return self._count

    def wait_beyond(self, count: int, timeout: float) -> None:
        """Return once more than `count` publications were announced, or after `timeout` [s]: read
        `count` before looking at the runs, and none announced meanwhile is missed."""
        with self._new:
            self._new.wait_for(lambda: self._count != count, timeout)

    def wait_after(self, latest: Callable[[], LiveSnapshot | None], seq: int, timeout: float) -> None:
        """Return once `latest()` is newer than seq `seq`, or after `timeout` [s]."""
        deadline = time.monotonic() + timeout
        with self._new:  # (a snapshot announced between the check and the wait is not missed)
            while (snap := latest()) is None or snap.seq <= seq:
                left = deadline - time.monotonic()
                if left <= 0:
                    return
                self._new.wait(left)
