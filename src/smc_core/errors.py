"""One exception root for smc-lab: every error raised on purpose by `smc_core` derives from `SmcError`."""

from __future__ import annotations


class SmcError(Exception):
    """Root of every error that smc_core raises on purpose."""


class ConfigError(SmcError, ValueError):
    """A setting is out of its domain (a negative or non-finite gain, a zero time step, ...)."""


class ModelError(SmcError):
    """A robot description cannot be used: it does not parse, or lacks the frame or joints we need."""


class TaskUnreachable(SmcError):
    """The task asks for a point the arm cannot reach (inverse kinematics does not converge)."""

    def __init__(self, message: str, *, t: float, point: tuple[float, float, float]) -> None:
        super().__init__(message)
        self.t = t
        """Task time of the first unreachable point [s]."""
        self.point = point
        """That point, in the world frame [m]."""

    def __reduce__(self):  # picklable (keyword-only arguments): it crosses process boundaries
        return (_unreachable, (str(self), self.t, self.point))


def _unreachable(message: str, t: float, point: tuple[float, float, float]) -> TaskUnreachable:
    return TaskUnreachable(message, t=t, point=point)


class SimulationDiverged(SmcError):
    """The closed loop left the sane region: a non-finite state, or a speed beyond the configured bound."""

    def __init__(self, message: str, *, t: float, joint: int, value: float) -> None:
        super().__init__(message)
        self.t = t
        """Simulation time at which it was detected [s]."""
        self.joint = joint
        """Index of the first offending joint (0-based)."""
        self.value = value
        """The offending joint velocity [rad/s] (may be nan or inf)."""

    def __reduce__(self):  # picklable (keyword-only arguments): it crosses process boundaries
        return (_diverged, (str(self), self.t, self.joint, self.value))


def _diverged(message: str, t: float, joint: int, value: float) -> SimulationDiverged:
    return SimulationDiverged(message, t=t, joint=joint, value=value)


class WorkersLost(SmcError):
    """The workers of a sweep or a search stopped answering (a Dask scheduler that died, a killed
    process): what they had finished is kept."""
