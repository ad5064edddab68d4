"""USOSMO: the uniform second-order sliding-mode observer of letter eq. (4)-(5), with its sign fixed.

Per joint, with eps = v - x2_hat (the velocity estimation error):

    x2_hat' = J tau + Theta + delta_hat + pi1 Psi1(eps)
    delta_hat' = + pi2 Psi2(eps)          (the letter prints -pi2; that sign diverges, docs/letter.md §2)
    Psi1(eps) = [eps]^0.5 + alpha [eps]^1.5
    Psi2(eps) = 0.5 [eps]^0 + 2 alpha eps + 1.5 alpha^2 [eps]^2     (= Psi1' Psi1)

where [x]^p = |x|^p sign(x). With delta_tilde = delta - delta_hat the error dynamics are the uniform
robust exact differentiator (letter eq. 6). Discretised with explicit Euler at the control period.
Vectorised (any leading batch shape); `Simulation` runs the same step on Python floats.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from . import _validate as check
from . import laws
from .param import param, validate


@dataclass(frozen=True)
class ObserverGains:
    """Gains of the USOSMO (letter eq. 4-5, Table 1)."""

    pi1: float | tuple[float, ...] = field(
        default=10.0,
        metadata=param(
            "π₁", "√(rad/s)/s", "observer gain on Ψ₁(ε), the velocity-error injection", 0.5, 100.0, 0.5,
            word="observer", bound="positive", per_joint=True,
        ),
    )  # fmt: skip
    pi2: float | tuple[float, ...] = field(
        default=60.0,
        metadata=param(
            "π₂", "rad/s³", "observer gain on Ψ₂(ε): δ̂′ = π₂ Ψ₂(ε)", 1.0, 600.0, 1.0,
            word="observer", bound="positive", per_joint=True,
        ),
    )  # fmt: skip
    alpha: float | tuple[float, ...] = field(
        default=2.0 * math.sqrt(30.0),
        metadata=param(
            "α", "(rad/s)⁻¹", "weight of the terms of Ψ₁, Ψ₂ that make convergence uniform", 0.0, 40.0, 0.01,
            word="observer", per_joint=True,
        ),
    )  # fmt: skip

    def __post_init__(self) -> None:
        validate(self)

    def per_joint(self, n: int) -> dict[str, tuple[float, ...]]:
        """Every gain as n values, by field name (ConfigError if a tuple has another length)."""
        return {
            f.name: check.per_joint("ObserverGains", f.name, getattr(self, f.name), n) for f in fields(self)
        }


def psi1(eps: np.ndarray, alpha: float | np.ndarray) -> np.ndarray:
    """Psi1(eps) = [eps]^0.5 + alpha [eps]^1.5, elementwise (`laws.psi1`)."""
    return np.vectorize(laws.psi1, otypes=[float])(eps, alpha)


def psi2(eps: np.ndarray, alpha: float | np.ndarray) -> np.ndarray:
    """Psi2(eps) = 0.5 [eps]^0 + 2 alpha eps + 1.5 alpha^2 [eps]^2, elementwise (= Psi1' Psi1)."""
    return np.vectorize(laws.psi2, otypes=[float])(eps, alpha)


def observer_step(
    x2_hat: np.ndarray,
    delta_hat: np.ndarray,
    v: np.ndarray,
    a_nominal: np.ndarray,
    gains: ObserverGains,
    dt: float,
) -> tuple[np.ndarray, np.ndarray]:
    """One explicit-Euler step of length dt [s] (`laws.observe`): the new (x2_hat, delta_hat).

    `v` is the measured joint velocity [rad/s]; `a_nominal` = Theta + J tau, the acceleration the
    nominal model predicts for the applied torque [rad/s^2]. Arrays of shape (n,).
    """
    x2_hat = np.asarray(x2_hat, dtype=float)
    n = x2_hat.shape[-1]
    state = np.zeros((laws.STATE_ROWS, n, 1))
    work = np.zeros((laws.WORK_ROWS, n, 1))
    state[laws.X2, :, 0] = x2_hat
    state[laws.DH, :, 0] = delta_hat
    state[laws.V, :, 0] = work[laws.V0, :, 0] = work[laws.VM, :, 0] = v
    work[laws.A, :, 0] = a_nominal
    per = gains.per_joint(n)
    params = laws.params_for(
        n, alpha=per["alpha"], k1=dt * np.asarray(per["pi1"]), k2=dt * np.asarray(per["pi2"])
    )
    laws.observe(state, params, work, dt, 0.0, np.zeros(0))
    return state[laws.X2, :, 0].copy(), state[laws.DH, :, 0].copy()
