"""The controllers: the letter's two sliding-mode laws, the super-twisting SMC and a computed-torque
PD, each through the nominal model, and the registry that names and draws them.

The letter's two are tau = rnea(q, v, a_cmd) = H0 a_cmd + V0 v + G0 with

    conventional SMC (eq. 12):  a_cmd = a_des - beta e_dot - Gamma s - (delta + rho) sign(s)
    USOSMO-SMC (eq. 9):         a_cmd = a_des - beta e_dot - Gamma s - rho sign(s) - delta_hat

which is the letter's tau = -J^-1 (Theta - a_des + beta e_dot + ... ) written through pinocchio.
Because tau comes from the nominal inverse dynamics, the nominal model predicts exactly a_cmd for it:
the controller returns a_cmd too, so that the observer needs no second dynamics call. These functions
call the compiled laws in `laws` (any leading batch shape), which every run uses.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import ClassVar, NamedTuple, Protocol

import numpy as np

from . import _validate as check
from . import laws
from .errors import ConfigError
from .model import RobotModel
from .param import declared, param, validate

Gain = float | tuple[float, ...]
"""One number for every joint, or a tuple with one value per joint."""


@dataclass(frozen=True)
class SmcGains:
    """Gains of the sliding-mode laws (letter Table 1; lambda1, lambda2 for the super-twisting SMC;
    omega_n, zeta for the computed-torque PD baseline). Gamma = diag(gamma).

    Each gain is one number for every joint, or a tuple with one value per joint. Each field's
    declaration (`param`) gives its symbol, unit, help and slider range (docs in `smc_core.param`).
    """

    beta: Gain = field(
        default=10.0,
        metadata=param(
            "β", "1/s", "slope of the sliding surface s = ė + β e", 0.5, 50.0, 0.5,
            word="slope", bound="positive", per_joint=True,
        ),
    )  # fmt: skip
    gamma: Gain = field(
        default=10.0,
        metadata=param(
            "Γ", "1/s", "reaching gain, the diagonal of Γ", 0.0, 100.0, 0.5, word="reaching", per_joint=True
        ),
    )
    rho: Gain = field(
        default=0.1,
        metadata=param(
            "ρ", "rad/s²", "switching gain ρ of every law", 0.0, 40.0, 0.1, word="switching", per_joint=True
        ),
    )
    delta_bound: Gain = field(
        default=16.0,
        metadata=param(
            "δ", "rad/s²", "conventional SMC only: its assumed bound on |δ|, which ψ(s) must dominate",
            0.0, 200.0, 0.5, word="bound (SMC)", per_joint=True,
        ),
    )  # fmt: skip
    boundary_layer: Gain = field(
        default=0.0,
        metadata=param(
            "φ_b", "rad/s", "width of the boundary layer of ψ(s); 0 keeps sign(s), the letter's choice",
            0.0, 1.0, 0.005, word="layer", per_joint=True,
        ),
    )  # fmt: skip
    lambda1: Gain = field(
        default=15.0,
        metadata=param(
            "λ₁", "√(rad/s)/s", "super-twisting SMC only: the gain of its √|s| ψ(s) term",
            0.0, 100.0, 0.5, word="super-twisting", per_joint=True,
        ),
    )  # fmt: skip
    lambda2: Gain = field(
        default=100.0,
        metadata=param(
            "λ₂", "rad/s³", "super-twisting SMC only: the gain of its integral term ν′ = λ₂ ψ(s)",
            0.0, 1000.0, 5.0, word="super-twisting", per_joint=True,
        ),
    )  # fmt: skip
    omega_n: Gain = field(
        default=10.0,
        metadata=param(
            "ω_n", "rad/s", "computed-torque PD only: its natural frequency, K_p = ω_n²", 0.5, 50.0, 0.5,
            word="computed torque", bound="positive", per_joint=True,
        ),
    )  # fmt: skip
    zeta: Gain = field(
        default=1.0,
        metadata=param(
            "ζ", "", "computed-torque PD only: its damping ratio, K_d = 2 ζ ω_n", 0.1, 3.0, 0.05,
            word="computed torque", bound="positive", per_joint=True,
        ),
    )  # fmt: skip
    reaching: str = field(
        default="exponential",
        metadata=param(
            "ṡ", "", "the reaching law of the SMC and the USOSMO-SMC (not the super-twisting SMC's)",
            word="reaching law",
            choices=(
                ("exponential", "exponential: Γ s + K ψ(s)"),
                ("constant", "constant rate: K ψ(s)"),
                ("power", "power rate: K |s|^a ψ(s)"),
            ),
        ),
    )  # fmt: skip
    reaching_power: float = field(
        default=0.5,
        metadata=param(
            "a", "", "the power rate reaching law's exponent on |s| (0 < a < 1)", 0.05, 0.95, 0.05,
            word="power rate", bound="fraction",
        ),
    )  # fmt: skip
    switching: str = field(
        default="sign",
        metadata=param(
            "ψ(s)", "", "the switching function of every law (tanh and the fraction need φ_b > 0)",
            word="switching",
            choices=(
                ("sign", "sign(s) (sat(s/φ_b) if φ_b > 0)"),
                ("tanh", "tanh(s/φ_b)"),
                ("fraction", "s/(|s| + φ_b)"),
            ),
        ),
    )  # fmt: skip

    def __post_init__(self) -> None:
        validate(self)
        if self.switching != "sign" and not np.all(np.asarray(self.boundary_layer, dtype=float) > 0):
            raise ConfigError(f"SmcGains.switching {self.switching!r} needs boundary_layer > 0 (its width)")

    def per_joint(self, n: int) -> dict[str, tuple[float, ...]]:
        """Every gain as n values, by field name (ConfigError if a tuple has another length)."""
        return {name: check.per_joint("SmcGains", name, getattr(self, name), n) for name in GAIN_FIELDS}


GAIN_FIELDS = tuple(name for name, p, _ in declared(SmcGains) if not p.choices)
"""The fields of SmcGains that are numbers (one, or one per joint)."""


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


def switch(s: np.ndarray, width) -> np.ndarray:
    """sign(s) where width == 0 (the letter's choice), else the boundary layer sat(s / width)."""
    return np.vectorize(laws.switch, otypes=[float])(s, width)


def switching_gain(name: str, gains: SmcGains) -> np.ndarray:
    """K in K psi(s) of the controller `name` (its law's `switch_gain`)."""
    return CONTROLLERS[name].switch_gain(gains)


def commanded_acceleration(
    q: np.ndarray,
    v: np.ndarray,
    ref: tuple[np.ndarray, np.ndarray, np.ndarray],
    delta_hat: np.ndarray | None,
    gains: SmcGains,
    switch_gain: float | np.ndarray,
    *,
    lambda1: float | tuple[float, ...] = 0.0,
    computed_torque: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """(a_cmd, s) with a_cmd = a_des - beta e_dot - Gamma s - (K + lambda1 |s|^1/2) psi(s)
    [- delta_hat], the integral term nu at 0 (`computed_torque`: a_cmd = a_des - K_d e_dot - K_p e
    instead): `laws.control` for states of shape (..., n) (any leading batch shape) and one
    reference (q_des, v_des, a_des)."""
    q = np.asarray(q, dtype=float)
    shape, n = q.shape, q.shape[-1]
    state = np.zeros((laws.STATE_ROWS, n, max(1, q.size // n)))
    state[laws.Q] = laws.columns(q, n)
    state[laws.V] = laws.columns(np.broadcast_to(v, shape), n)
    if delta_hat is not None:
        state[laws.DH] = laws.columns(np.broadcast_to(delta_hat, shape), n)
    per = gains.per_joint(n)
    params = laws.params_for(
        n,
        state.shape[2],
        beta=per["beta"],
        gamma=per["gamma"],
        width=per["boundary_layer"],
        K=np.broadcast_to(np.asarray(switch_gain, dtype=float), (n,)),
        uses=0.0 if delta_hat is None else 1.0,
        switching=laws.SWITCHINGS[gains.switching],
        lambda1=np.broadcast_to(np.asarray(lambda1, dtype=float), (n,)),
        pd=1.0 if computed_torque else 0.0,
        kp=np.asarray(per["omega_n"]) ** 2,
        kdv=2.0 * np.asarray(per["zeta"]) * np.asarray(per["omega_n"]),
    )
    work = np.zeros((laws.WORK_ROWS, *state.shape[1:]))
    reference = np.stack([np.broadcast_to(np.asarray(r, dtype=float), (n,)) for r in ref])[:, None, :]
    laws.measure(np.zeros(n), state, params, work)  # (exact: the law reads the state as it is)
    laws.control(0, reference, state, params, work)
    return work[laws.A].T.reshape(shape), work[laws.S].T.reshape(shape)


@dataclass
class SlidingModeLaw:
    """One of the sliding-mode laws as a callable on one state: tau = rnea(q, v, a_cmd), with the
    law's own switching gain, lambda1 term and use of delta_hat (`laws.control`)."""

    model: RobotModel
    gains: SmcGains
    name: ClassVar[str]
    uses_observer: ClassVar[bool]
    twisting: ClassVar[bool] = False
    """Whether the lambda1 |s|^1/2 psi(s) term and the integral nu' = lambda2 psi(s) act."""
    computed_torque: ClassVar[bool] = False
    """Whether the law is the PD of `ComputedTorquePD` instead of the sliding surface's terms."""

    @staticmethod
    def switch_gain(gains: SmcGains) -> np.ndarray:
        """K in K psi(s) [rad/s^2]: rho unless a law says otherwise."""
        return np.asarray(gains.rho, dtype=float)

    def __call__(self, q, v, ref, delta_hat) -> ControlOutput:
        a_cmd, s = commanded_acceleration(
            q,
            v,
            ref,
            delta_hat if self.uses_observer else None,
            self.gains,
            switching_gain(self.name, self.gains),
            lambda1=self.gains.lambda1 if self.twisting else 0.0,
            computed_torque=self.computed_torque,
        )
        return ControlOutput(self.model.rnea(q, v, a_cmd), a_cmd, s)


@dataclass
class ConventionalSMC(SlidingModeLaw):
    """Conventional SMC, letter eq. (12): switching gain delta + rho covers the whole uncertainty."""

    name: ClassVar[str] = "smc"
    uses_observer: ClassVar[bool] = False

    @staticmethod
    def switch_gain(gains: SmcGains) -> np.ndarray:
        """delta + rho: the switching term must dominate the whole uncertainty."""
        return np.asarray(gains.delta_bound, dtype=float) + np.asarray(gains.rho, dtype=float)


@dataclass
class ObserverSMC(SlidingModeLaw):
    """The letter's proposed USOSMO-SMC, eq. (9): delta_hat cancels the uncertainty, rho the rest."""

    name: ClassVar[str] = "usosmo"
    uses_observer: ClassVar[bool] = True


@dataclass
class SuperTwistingSMC(SlidingModeLaw):
    """Super-twisting SMC (Levant's second-order sliding mode) on the letter's s, with its nominal
    feedforward: a continuous control, lambda1 |s|^1/2 psi(s) plus the integral nu of
    lambda2 psi(s), in place of the discontinuous K sign(s); it uses no observer. Stateful (nu):
    `Simulation` and `BatchSimulation` run it; one call here is the law with nu = 0."""

    name: ClassVar[str] = "sta"
    uses_observer: ClassVar[bool] = False
    twisting: ClassVar[bool] = True

    @staticmethod
    def switch_gain(gains: SmcGains) -> np.ndarray:
        """0: its switching acts through lambda1 and lambda2."""
        return np.zeros_like(np.asarray(gains.rho, dtype=float))


@dataclass
class ComputedTorquePD(SlidingModeLaw):
    """The baseline a course compares against: computed torque with a PD and no switching term,
    a_cmd = a_des - K_d e_dot - K_p e with K_p = omega_n^2 and K_d = 2 zeta omega_n, through the
    same nominal model. The letter's defaults (omega_n = 10, zeta = 1) are the PD part of its
    sliding-mode laws (K_p = beta Gamma, K_d = beta + Gamma): what the robust terms add to it."""

    name: ClassVar[str] = "ctc"
    uses_observer: ClassVar[bool] = False
    computed_torque: ClassVar[bool] = True

    @staticmethod
    def switch_gain(gains: SmcGains) -> np.ndarray:
        """0: it has no switching term."""
        return np.zeros_like(np.asarray(gains.rho, dtype=float))


class ControllerInfo(NamedTuple):
    """How a controller is named and drawn everywhere (files, plots, tables, the 3-D scene)."""

    law: type[SlidingModeLaw]
    """The control law."""
    short: str
    """For legends: "SMC", "USOSMO"."""
    label: str
    """For sentences and tables: "SMC", "USOSMO-SMC"."""
    title: str
    """With the letter's equation: "Conventional SMC (eq. 12)"."""
    color: str
    """Its colour in figures and the scene ("#rrggbb")."""
    dash: tuple[float, ...] = ()
    """Its line's dash pattern in every chart and figure: (on, off) lengths [px]; () is solid."""
    line: str = "solid"
    """That dash in a word, for a chart's key ("dashed")."""
    side: float = 0.0
    """Where its arm stands in the 3-D scene, across the path: -1, 0 or +1 times the arms' spacing."""
    below: bool = False
    """Drawn beneath the others' lines (a switching law's band would hide them)."""

    @property
    def key(self) -> str:
        """Its line style in words, for a chart's title: "SMC dashed"."""
        return f"{self.label} {self.line}"

    @property
    def uses_observer(self) -> bool:
        """Whether delta_hat feeds the law (the observer runs beside every controller)."""
        return self.law.uses_observer


REGISTRY: dict[str, ControllerInfo] = {
    "smc": ControllerInfo(
        ConventionalSMC, "SMC", "SMC", "SMC (eq. 12)", "#d62728", (7.0, 4.0), "dashed", -1.0, True
    ),
    "usosmo": ControllerInfo(ObserverSMC, "USOSMO", "USOSMO-SMC", "USOSMO-SMC (eq. 9)", "#1f77b4"),
    "sta": ControllerInfo(
        SuperTwistingSMC, "STA", "STA-SMC", "Super-twisting SMC", "#2ca02c", (2.0, 3.0), "dotted", 1.0
    ),
    "ctc": ControllerInfo(
        ComputedTorquePD,
        "CTC",
        "CTC-PD",
        "Computed-torque PD",
        "#ff7f0e",
        (8.0, 3.0, 2.0, 3.0),
        "dash-dotted",
        2.0,
    ),
}
"""Every controller by its short name (the one in files and flags): the one place to register a law."""
LETTERS_PAIR: tuple[str, str] = ("smc", "usosmo")
"""The letter's comparison, the pair a run, a search and a settings file take by default: the
conventional SMC (eq. 12) against the USOSMO-SMC (eq. 9)."""


class _Laws(Mapping[str, "type[SlidingModeLaw]"]):
    """The law of each registered controller, read from REGISTRY at each look-up (a law registered
    late is found here too: nothing is copied at import)."""

    def __getitem__(self, name: str) -> type[SlidingModeLaw]:
        return REGISTRY[name].law

    def __iter__(self) -> Iterator[str]:
        return iter(REGISTRY)

    def __len__(self) -> int:
        return len(REGISTRY)


CONTROLLERS: Mapping[str, type[SlidingModeLaw]] = _Laws()
"""Controller classes by their short name (a view of REGISTRY)."""
