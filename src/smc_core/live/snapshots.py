"""What a live run publishes: frozen snapshots (latest wins) and events (ordered, never dropped)."""

from __future__ import annotations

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
    [rad/s^2], switch_rate (sign changes of s per second) [1/s]."""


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
    """Simulation time [s]."""
    rtf: float
    """Measured real-time factor over the last second [-]."""
    runs: tuple[RunView, ...]
    path: np.ndarray
    """The desired end-effector path over the whole run, (M, 3) [m], for drawing."""
    robot: str
    """Which arm: the URDF path and the locked joints (changes when the robot does)."""
    joint_names: tuple[str, ...]
    """The simulated joints, in the order of every joint vector here."""


def robot_key(model: RobotModel) -> str:
    """Names an arm (its URDF and locked joints) in snapshots, so that a view sees when it changes."""
    return f"{model.path}{sorted(model.lock.items())}"


class LiveEvent(NamedTuple):
    """Something every viewer should be told once (ordered, never dropped)."""

    kind: Literal["diverged", "error", "info"]
    message: str
