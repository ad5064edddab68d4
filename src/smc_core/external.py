"""External torques on the true plant, which no controller knows of: kicks and a spring push.

Both enter the plant as tau_ext (`laws.plant_input`: q'' comes from tau + tau_ext - f_r - tau_d),
so the true lumped uncertainty delta sees them and the observer's delta_hat must catch them.
Every log records tau_ext per step (CSV columns tau_ext1..n; zero without one).

- A kick is a torque impulse [N m s] on one joint or on all, at a time t: tau_ext = impulse / dt
  over the control step that starts at round(t / dt) dt. `smc-sim run --kick T:JOINT:IMPULSE`.
- A push is MuJoCo's viewer perturbation: a spring from the end effector to a target point,
  f = k (x_target - x_ee) - c x_ee' [N] with c = 2 sqrt(k m) (critically damped for a mass m), as
  tau_ext = J_ee^T f, evaluated at the start of every control step. The spring's stretch is capped
  at MAX_STRETCH, so that a pointer far away pulls no harder than one at that distance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _validate as check
from .errors import ConfigError
from .model import RobotModel

MAX_IMPULSE = 1e4
"""Largest kick [N m s] (a bound against typing mistakes; the letter's arm is shaken by ~1)."""
MAX_STRETCH = 0.5
"""Longest stretch of the push's spring [m]."""


@dataclass(frozen=True)
class Kick:
    """A torque impulse on the true plant."""

    t: float
    """When [s]: it acts over the control step that starts at round(t / dt) dt."""
    joint: int | None
    """Which joint, counted from 1; None for every joint."""
    impulse: float
    """Size [N m s] (tau_ext = impulse / dt for one control step); may be negative."""

    def __post_init__(self) -> None:
        check.non_negative("Kick", "t", self.t)
        if self.joint is not None and (
            isinstance(self.joint, bool) or not isinstance(self.joint, int) or self.joint < 1
        ):
            raise ConfigError(
                f"Kick.joint must be a joint number from 1, or None for all, got {self.joint!r}"
            )
        check.finite("Kick", "impulse", self.impulse)
        if abs(self.impulse) > MAX_IMPULSE:
            raise ConfigError(f"Kick.impulse must be within ±{MAX_IMPULSE:g} N m s, got {self.impulse!r}")

    def torque(self, n: int, dt: float) -> np.ndarray:
        """tau_ext over its control step, (n,) [N m]; ConfigError if the arm has no such joint."""
        if self.joint is not None and self.joint > n:
            raise ConfigError(f"a kick on joint {self.joint}: the arm has {n} joints")
        out = np.zeros(n)
        if self.joint is None:
            out[:] = self.impulse / dt
        else:
            out[self.joint - 1] = self.impulse / dt
        return out


def parse_kick(text: str) -> Kick:
    """ "T:JOINT:IMPULSE" (JOINT a number from 1, or "all") -> Kick; ConfigError if malformed."""
    parts = text.split(":")
    if len(parts) != 3:
        raise ConfigError(f"a kick is T:JOINT:IMPULSE (e.g. 5:2:0.5 or 5:all:-1), got {text!r}")
    try:
        t, impulse = float(parts[0]), float(parts[2])
        joint = None if parts[1].strip() == "all" else int(parts[1])
    except ValueError:
        raise ConfigError(
            f"a kick is T:JOINT:IMPULSE with numbers (JOINT from 1, or all), got {text!r}"
        ) from None
    if not (math.isfinite(t) and math.isfinite(impulse)):
        raise ConfigError(f"a kick's time and impulse must be finite, got {text!r}")
    return Kick(t, joint, impulse)


def kick_torques(kicks: tuple[Kick, ...], n: int, dt: float, steps: int) -> dict[int, np.ndarray]:
    """tau_ext of every kick by control step (kicks on one step add up); kicks after the run's end
    are refused in words."""
    out: dict[int, np.ndarray] = {}
    for kick in kicks:
        k = round(kick.t / dt)
        if k >= steps:
            raise ConfigError(f"a kick at t = {kick.t:g} s: the run ends at {steps * dt:g} s")
        out[k] = out.get(k, np.zeros(n)) + kick.torque(n, dt)
    return out


@dataclass(frozen=True)
class Push:
    """A spring from the end effector to `target`, critically damped for `mass`."""

    target: tuple[float, float, float]
    """Where the spring pulls the end effector to, in the arm's base frame [m]."""
    stiffness: float = 100.0
    """k [N/m]."""
    mass: float = 1.0
    """m for the damping c = 2 sqrt(k m) [kg] (the live run uses the end effector's link's mass)."""

    def __post_init__(self) -> None:
        check.numbers("Push", "target", tuple(self.target), length=3)
        check.non_negative("Push", "stiffness", self.stiffness)
        check.positive("Push", "mass", self.mass)

    def force(self, model: RobotModel, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(tau_ext (n,) [N m], f (3,) [N]) at the state (q, v)."""
        x, J = model.ee_kinematics(q)
        damping = 2.0 * math.sqrt(self.stiffness * self.mass)
        stretch = np.asarray(self.target, dtype=float) - x
        length = float(np.linalg.norm(stretch))
        if length > MAX_STRETCH:
            stretch *= MAX_STRETCH / length
        f = self.stiffness * stretch - damping * (J @ v)
        return J.T @ f, f
