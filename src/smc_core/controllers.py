"""The two controllers the letter compares, as computed-torque sliding-mode laws on the nominal model.

Both are tau = rnea(q, v, a_cmd) = H0 a_cmd + V0 v + G0 with

    conventional SMC (eq. 12):  a_cmd = a_des - beta e_dot - Gamma s - (delta + rho) sign(s)
    USOSMO-SMC (eq. 9):         a_cmd = a_des - beta e_dot - Gamma s - rho sign(s) - delta_hat

which is the letter's tau = -J^-1 (Theta - a_des + beta e_dot + ... ) written through pinocchio.
Because tau comes from the nominal inverse dynamics, the nominal model predicts exactly a_cmd for it:
the controller returns a_cmd too, so that the observer needs no second dynamics call. These functions
are vectorised (any leading batch shape); `Simulation` runs the same laws on Python floats.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, NamedTuple, Protocol

import numpy as np

from . import _validate as check
from .model import RobotModel
from .sliding import sliding_surface


@dataclass(frozen=True)
class SmcGains:
    """Gains of both sliding-mode laws (letter Table 1). Gamma = diag(gamma, ..., gamma)."""

    beta: float = 10.0
    """Slope of the sliding surface s = e_dot + beta e [1/s]."""
    gamma: float = 10.0
    """Reaching gain, the diagonal of Gamma [1/s]."""
    rho: float = 0.1
    """Switching gain rho (both laws) [rad/s^2]."""
    delta_bound: float = 16.0
    """Conventional SMC only: the assumed bound delta on |delta| that sign(s) must dominate [rad/s^2]."""
    boundary_layer: float = 0.0
    """Width phi_b of the boundary layer sat(s / phi_b); 0 keeps sign(s), the letter's choice [rad/s]."""

    def __post_init__(self) -> None:
        check.positive("SmcGains", "beta", self.beta)
        check.non_negative("SmcGains", "gamma", self.gamma)
        check.non_negative("SmcGains", "rho", self.rho)
        check.non_negative("SmcGains", "delta_bound", self.delta_bound)
        check.non_negative("SmcGains", "boundary_layer", self.boundary_layer)


class ControlOutput(NamedTuple):
    """What a controller decides in one control step."""

    tau: np.ndarray
    """Joint torque to apply [N m], shape (..., n)."""
    a_nominal: np.ndarray
    """Acceleration the nominal model predicts for tau, Theta + J tau [rad/s^2]."""
    s: np.ndarray
    """Sliding variable s = e_dot + beta e [rad/s]."""


class Controller(Protocol):
    """A control law: joint state, reference and the observer's estimate in, torque out."""

    name: str
    """Short name used in files and plots ("smc", "usosmo")."""
    uses_observer: bool
    """Whether delta_hat feeds the law."""
    gains: SmcGains

    def __call__(
        self,
        q: np.ndarray,
        v: np.ndarray,
        ref: tuple[np.ndarray, np.ndarray, np.ndarray],
        delta_hat: np.ndarray,
    ) -> ControlOutput: ...


def switch(s: np.ndarray, width: float) -> np.ndarray:
    """sign(s) when width == 0 (the letter's choice), else the boundary layer sat(s / width)."""
    s = np.asarray(s, dtype=float)
    return np.clip(s / width, -1.0, 1.0) if width > 0.0 else np.sign(s)


def switching_gain(name: str, gains: SmcGains) -> float:
    """K in K switch(s): delta + rho for the conventional SMC (eq. 12), rho for the USOSMO-SMC (eq. 9)."""
    return gains.delta_bound + gains.rho if name == "smc" else gains.rho


def commanded_acceleration(
    q: np.ndarray,
    v: np.ndarray,
    ref: tuple[np.ndarray, np.ndarray, np.ndarray],
    delta_hat: np.ndarray | None,
    gains: SmcGains,
    switch_gain: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(a_cmd, s) with a_cmd = a_des - beta e_dot - Gamma s - K switch(s) [- delta_hat], elementwise."""
    q_des, v_des, a_des = (np.asarray(x, dtype=float) for x in ref)
    e_dot = np.asarray(v, dtype=float) - v_des
    s = sliding_surface(np.asarray(q, dtype=float) - q_des, e_dot, gains.beta)
    a_cmd = a_des - gains.beta * e_dot - gains.gamma * s - switch_gain * switch(s, gains.boundary_layer)
    if delta_hat is not None:
        a_cmd = a_cmd - delta_hat
    return a_cmd, s


@dataclass
class ConventionalSMC:
    """Conventional SMC, letter eq. (12): switching gain delta + rho covers the whole uncertainty."""

    model: RobotModel
    gains: SmcGains
    name: ClassVar[str] = "smc"
    uses_observer: ClassVar[bool] = False

    def __call__(self, q, v, ref, delta_hat) -> ControlOutput:
        a_cmd, s = commanded_acceleration(q, v, ref, None, self.gains, switching_gain("smc", self.gains))
        return ControlOutput(self.model.rnea(q, v, a_cmd), a_cmd, s)


@dataclass
class ObserverSMC:
    """The letter's proposed USOSMO-SMC, eq. (9): delta_hat cancels the uncertainty, rho the rest."""

    model: RobotModel
    gains: SmcGains
    name: ClassVar[str] = "usosmo"
    uses_observer: ClassVar[bool] = True

    def __call__(self, q, v, ref, delta_hat) -> ControlOutput:
        a_cmd, s = commanded_acceleration(q, v, ref, delta_hat, self.gains, self.gains.rho)
        return ControlOutput(self.model.rnea(q, v, a_cmd), a_cmd, s)


CONTROLLERS = {"smc": ConventionalSMC, "usosmo": ObserverSMC}
"""Controller classes by their short name."""
