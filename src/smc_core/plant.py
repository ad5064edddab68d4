"""The true robot of letter eq. (1): heavier than its model, with friction and an external disturbance.

    H q'' + V q' + G + f_r(q') + tau_d = tau,   H = (1+u) H0, V = (1+u) V0, G = (1+u) G0

so that q'' = aba0(q, v, (tau - f_r - tau_d) / (1 + u)): one nominal forward-dynamics call.
Friction f_r = s_j (coulomb sign(v) + viscous v) per joint; the disturbance is the letter's
(docs/letter.md §1),

    tau_d,j = k_d s_j ( sum_m A_jm sin(w_m t) + c_j [q_j]^0.8 ),

where s_j (`joint_scale`, 1 for the letter's arm) sizes both for another arm (see robots.py).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from . import _validate as check
from . import laws
from .errors import ConfigError
from .model import RobotModel
from .param import param, validate


@dataclass(frozen=True)
class Disturbance:
    """An external joint disturbance: sinusoids in time plus a term in the joint position."""

    amplitudes: tuple[tuple[float, ...], ...] = (
        (6.0, 4.0, 0.0, 2.0),
        (5.0, 1.0, 0.0, 2.0),
        (7.0, 0.0, 3.0, 2.0),
    )
    """A[j][m]: amplitude of sin(w_m t) on joint j [N m]."""
    frequencies: tuple[float, ...] = (2.0, 0.5, 1.0 / 3.0, 1.0)
    """w_m [rad/s]."""
    position_gains: tuple[float, ...] = (3.0, 2.0, 3.0)
    """c_j: coefficient of [q_j]^exponent [N m / rad^exponent]."""
    exponent: float = 0.8
    """Exponent of the position term (signed power)."""

    def __post_init__(self) -> None:
        check.numbers("Disturbance", "position_gains", self.position_gains)
        check.numbers("Disturbance", "frequencies", self.frequencies)
        if not isinstance(self.amplitudes, tuple):
            raise ConfigError(f"Disturbance.amplitudes must be a tuple of rows, got {self.amplitudes!r}")
        for j, row in enumerate(self.amplitudes):
            check.numbers("Disturbance", f"amplitudes[{j}]", row)
        n = len(self.position_gains)
        if len(self.amplitudes) != n or any(len(r) != len(self.frequencies) for r in self.amplitudes):
            raise ConfigError(
                "Disturbance.amplitudes must have one row per joint and one column per frequency"
            )
        # [q]^p with p <= 0 is infinite at q = 0 (the arm passes through it): only p > 0 is a torque.
        check.positive("Disturbance", "exponent", self.exponent)

    @classmethod
    def cycled(cls, n: int) -> Disturbance:
        """The letter's three rows repeated over n joints (joint j takes row j mod 3)."""
        base = cls()
        return cls(
            amplitudes=tuple(base.amplitudes[j % 3] for j in range(n)),
            frequencies=base.frequencies,
            position_gains=tuple(base.position_gains[j % 3] for j in range(n)),
            exponent=base.exponent,
        )

    @property
    def n(self) -> int:
        """Number of joints it acts on."""
        return len(self.position_gains)

    def waves(self, t: np.ndarray) -> np.ndarray:
        """The time part sum_m A_jm sin(w_m t) at times t of shape (N,); returns (N, n) [N m]."""
        t = np.asarray(t, dtype=float)
        return np.sin(np.outer(t, self.frequencies)) @ np.asarray(self.amplitudes, dtype=float).T


LETTER_DISTURBANCE = Disturbance()
"""The letter's tau_d for its 3-DOF arm (section 5)."""


@dataclass(frozen=True)
class PlantSettings:
    """How the true robot departs from its nominal model (docs/letter.md §1)."""

    uncertainty: float = field(
        default=0.3,
        metadata=param("u", "", "model error: the true H, V, G are (1 + u) × the URDF's", 0.0, 1.0, 0.05,
                       word="model error"),
    )  # fmt: skip
    disturbance_scale: float = field(
        default=1.0,
        metadata=param("k_d", "", "multiplies the letter's disturbance τ_d", 0, 5, 0.05, word="disturbance"),
    )
    friction: bool = True
    """Whether the friction f_r acts at all."""
    coulomb: float = field(
        default=0.01,
        metadata=param("f_c", "N m", "Coulomb friction, the coefficient of sign(φ̇)", 0.0, 5.0, 0.01,
                       word="Coulomb"),
    )  # fmt: skip
    viscous: float = field(
        default=2.0,
        metadata=param("f_v", "N m s/rad", "viscous friction, the coefficient of φ̇", 0.0, 10.0, 0.1,
                       word="viscous"),
    )  # fmt: skip
    disturbance: Disturbance = field(default_factory=Disturbance)
    """The disturbance's shape (amplitudes, frequencies, position term)."""
    joint_scale: tuple[float, ...] | None = None
    """Per-joint factor on tau_d and f_r, to size them for another arm; None is 1 everywhere [-]."""

    def __post_init__(self) -> None:
        if not isinstance(self.friction, bool):
            raise ConfigError(f"PlantSettings.friction must be True or False, got {self.friction!r}")
        if not isinstance(self.disturbance, Disturbance):
            raise ConfigError(f"PlantSettings.disturbance must be a Disturbance, got {self.disturbance!r}")
        validate(self)
        if self.joint_scale is not None:
            check.numbers("PlantSettings", "joint_scale", self.joint_scale)
            if len(self.joint_scale) != self.disturbance.n:
                raise ConfigError(
                    f"PlantSettings.joint_scale has {len(self.joint_scale)} entries, "
                    f"the disturbance {self.disturbance.n}"
                )
            for j, x in enumerate(self.joint_scale):
                check.non_negative("PlantSettings", f"joint_scale[{j}]", x)

    def scale(self) -> np.ndarray:
        """The per-joint factor on tau_d and f_r, shape (n,)."""
        if self.joint_scale is None:
            return np.ones(self.disturbance.n)
        return np.asarray(self.joint_scale, dtype=float)


def friction_torque(v: np.ndarray, settings: PlantSettings) -> np.ndarray:
    """f_r(v) = coulomb sign(v) + viscous v per joint [N m]; zero when friction is off."""
    v = np.asarray(v, dtype=float)
    zero = np.zeros_like(v)
    return -effective_torque(
        zero, zero, v, zero, dataclasses.replace(settings, disturbance_scale=0.0, uncertainty=0.0)
    )


def effective_torque(
    tau: np.ndarray, q: np.ndarray, v: np.ndarray, wave: np.ndarray, settings: PlantSettings
) -> np.ndarray:
    """(tau - f_r(v) - tau_d) / (1 + u): the torque that gives the true q'' through the nominal aba [N m].

    `wave` is the disturbance's time part at this instant (`Disturbance.waves`); arrays of shape
    (n,). `laws.plant_input` on one state.
    """
    q = np.asarray(q, dtype=float)
    n = q.shape[-1]
    d, scale = settings.disturbance, settings.scale()
    c, b = (settings.coulomb, settings.viscous) if settings.friction else (0.0, 0.0)
    params = laws.params_for(
        n,
        kd=settings.disturbance_scale * scale,
        pgain=np.asarray(d.position_gains, dtype=float),
        exponent=float(d.exponent),
        coulomb=c * scale,
        viscous=b * scale,
        inv_1u=1.0 / (1.0 + settings.uncertainty),
    )
    state = np.zeros((laws.STATE_ROWS, n, 1))
    state[laws.Q, :, 0], state[laws.V, :, 0] = q, v
    work = np.zeros((laws.WORK_ROWS, n, 1))
    tau = np.asarray(tau, dtype=float)
    laws.plant_input(np.asarray(wave, dtype=float), tau, tau, state, params, work)
    return work[laws.TE, :, 0].copy()


def true_acceleration(
    model: RobotModel,
    tau: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
    wave: np.ndarray,
    settings: PlantSettings,
) -> np.ndarray:
    """The true robot's q'' = aba0(q, v, effective_torque(...)) [rad/s^2], for one state of shape (n,)."""
    return model.aba(q, v, effective_torque(tau, q, v, wave, settings))
