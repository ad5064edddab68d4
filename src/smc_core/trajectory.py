"""The letter's Cartesian task (section 5): a circle in the y-z plane drifting along x.

X = 0.85 - 0.01 t,  Y = 0.2 + 0.2 sin(0.5 t),  Z = 0.7 + 0.2 cos(0.5 t)   [m]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _validate as check
from .errors import ConfigError


@dataclass(frozen=True)
class CartesianTask:
    """A circle of radius `radius` in the y-z plane around `center`, whose centre drifts along x."""

    center: tuple[float, float, float] = (0.85, 0.2, 0.7)
    """Circle centre at t = 0, world frame [m]."""
    radius: float = 0.2
    """Circle radius [m]."""
    omega: float = 0.5
    """Angular rate around the circle [rad/s]."""
    drift: float = -0.01
    """Speed of the centre along x [m/s]."""

    def __post_init__(self) -> None:
        check.numbers("CartesianTask", "center", self.center, length=3)
        check.non_negative("CartesianTask", "radius", self.radius)
        check.finite("CartesianTask", "omega", self.omega)
        check.finite("CartesianTask", "drift", self.drift)

    def position(self, t: np.ndarray) -> np.ndarray:
        """Desired end-effector position at times t, shape t.shape + (3,) [m]."""
        t = np.asarray(t, dtype=float)
        cx, cy, cz = self.center
        w = self.omega * t
        return np.stack(
            [cx + self.drift * t, cy + self.radius * np.sin(w), cz + self.radius * np.cos(w)], axis=-1
        )

    def velocity(self, t: np.ndarray) -> np.ndarray:
        """Its time derivative [m/s]."""
        t = np.asarray(t, dtype=float)
        w = self.omega * t
        rw = self.radius * self.omega
        return np.stack([np.full_like(t, self.drift), rw * np.cos(w), -rw * np.sin(w)], axis=-1)

    def acceleration(self, t: np.ndarray) -> np.ndarray:
        """Its second time derivative [m/s^2]."""
        t = np.asarray(t, dtype=float)
        w = self.omega * t
        rw2 = self.radius * (self.omega * self.omega)  # (not omega**2: a float's ** raises on overflow)
        return np.stack([np.zeros_like(t), -rw2 * np.sin(w), -rw2 * np.cos(w)], axis=-1)


@dataclass(frozen=True)
class JointTask:
    """q_des,j(t) = center_j + amplitude (sin(omega t + j phase_step) - sin(j phase_step)), per joint.

    It starts at `center` (the offset makes q_des(0) = center) and needs no inverse kinematics.
    """

    center: tuple[float, ...]
    """Posture the joints move about [rad]."""
    amplitude: float = 0.3
    """Amplitude of every joint's sinusoid [rad]."""
    omega: float = 0.5
    """Angular rate [rad/s]."""
    phase_step: float = 0.7
    """Phase of joint j is j times this [rad]."""

    def __post_init__(self) -> None:
        check.numbers("JointTask", "center", self.center)
        if not self.center:
            raise ConfigError("JointTask.center must have one entry per joint, got ()")
        check.non_negative("JointTask", "amplitude", self.amplitude)
        check.finite("JointTask", "omega", self.omega)
        check.finite("JointTask", "phase_step", self.phase_step)

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, v, a) at times t, each of shape (N, n) [rad, rad/s, rad/s^2]."""
        t = np.asarray(t, dtype=float)[:, None]
        phase = self.phase_step * np.arange(len(self.center))
        w = self.omega
        arg = w * t + phase
        q = np.asarray(self.center) + self.amplitude * (np.sin(arg) - np.sin(phase))
        return q, self.amplitude * w * np.cos(arg), -self.amplitude * w * w * np.sin(arg)
