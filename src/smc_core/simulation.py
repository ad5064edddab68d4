"""Fixed-step closed-loop simulation of the letter's setup: plant, observer and one controller.

One control step of length dt, from t_k = k dt:

1. the controller reads (q_k, v_k), the reference at t_k and the observer's delta_hat_k, and returns
   tau_k (held constant over the step, zero-order hold) and a_nom_k = Theta + J tau_k;
2. the true plant is integrated over [t_k, t_k + dt] with `substeps` semi-implicit Euler sub-steps
   (v += h q''(t, q, v, tau_k), then q += h v, with h = dt / substeps);
3. the true lumped uncertainty of the step is delta_k = (v_{k+1} - v_k) / dt - a_nom_k, the mean
   true acceleration minus the nominal prediction (docs/letter.md §1: from the true acceleration);
4. the observer takes one explicit-Euler step with the measured v_k and a_nom_k.

The observer runs under both controllers (so SMC's plots can show what it would have estimated);
only the USOSMO-SMC uses its estimate.

The step is one fused loop over the joints on Python floats, with two pinocchio calls (rnea for the
controller, aba for the plant). For a handful of joints numpy's ~1 us per call would dominate; the
vectorised laws in `controllers`, `observer` and `plant` define the same arithmetic, and
tests/test_simulation.py checks that a step here equals their composition.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal, NamedTuple

import numpy as np

from . import _validate as check
from ._kernel import OBSERVER_BOUND, advance_for
from .controllers import CONTROLLERS, SmcGains, switching_gain
from .errors import ConfigError, SimulationDiverged
from .ik import DEFAULT_SEED, joint_reference
from .log import RunLog
from .model import RobotModel
from .observer import ObserverGains
from .plant import PlantSettings
from .reference import Reference
from .trajectory import CartesianTask, JointTask

ControllerName = Literal["smc", "usosmo"]

MAX_STEPS = 2_000_000
"""Longest run, in control steps (2000 s at 1 ms, 200 s at 0.1 ms). A run holds about 1.5 kB per
control step at its peak (the reference, the logs, the IK's work arrays: measured 430 MB for 2e5
steps), so the longest takes about 3 GB."""
MAX_SUBSTEPS = 10_000_000
"""Longest run, in plant sub-steps (`substeps` per control step)."""


@dataclass(frozen=True)
class SimConfig:
    """Everything a run depends on. Defaults are the letter's (Table 1, section 5, docs/letter.md)."""

    controller: ControllerName = "usosmo"
    """Which law closes the loop: "smc" (eq. 12) or "usosmo" (eq. 9)."""
    dt: float = 1e-3
    """Control period [s]."""
    duration: float = 20.0
    """Length of the run [s]."""
    substeps: int = 1
    """Plant integration sub-steps per control period (semi-implicit Euler) [-]."""
    initial_offset: tuple[float, ...] = (0.1, -0.1, 0.1)
    """q(0) - q_des(0) [rad]; v(0) = 0."""
    max_speed: float = 100.0
    """A joint speed beyond this counts as divergence [rad/s]."""
    posture: tuple[float, ...] | None = None
    """IK seed, and the posture a redundant arm stays nearest to [rad]; None: the default arm's."""
    smc: SmcGains = field(default_factory=SmcGains)
    """Sliding-mode gains (both laws)."""
    observer: ObserverGains = field(default_factory=ObserverGains)
    """USOSMO gains."""
    plant: PlantSettings = field(default_factory=PlantSettings)
    """Model error, friction and disturbance of the true robot."""
    task: CartesianTask | JointTask = field(default_factory=CartesianTask)
    """The end-effector path, or a joint-space task."""

    def __post_init__(self) -> None:
        if not isinstance(self.controller, str) or self.controller not in CONTROLLERS:
            raise ConfigError(
                f"SimConfig.controller must be one of {', '.join(CONTROLLERS)}, got {self.controller!r}"
            )
        if not isinstance(self.task, (CartesianTask, JointTask)):
            raise ConfigError(f"SimConfig.task must be a CartesianTask or a JointTask, got {self.task!r}")
        if self.posture is not None:
            check.numbers("SimConfig", "posture", self.posture)
        for name, kind in (("smc", SmcGains), ("observer", ObserverGains), ("plant", PlantSettings)):
            if not isinstance(getattr(self, name), kind):
                raise ConfigError(f"SimConfig.{name} must be a {kind.__name__}, got {getattr(self, name)!r}")
        if not isinstance(self.initial_offset, tuple):
            raise ConfigError(
                f"SimConfig.initial_offset must be a tuple of angles, got {self.initial_offset!r}"
            )
        check.positive("SimConfig", "dt", self.dt)
        check.positive("SimConfig", "duration", self.duration)
        if isinstance(self.substeps, bool) or not isinstance(self.substeps, int) or self.substeps < 1:
            raise ConfigError(f"SimConfig.substeps must be an integer >= 1, got {self.substeps!r}")
        for i, x in enumerate(self.initial_offset):
            check.finite("SimConfig", f"initial_offset[{i}]", x)
        check.positive("SimConfig", "max_speed", self.max_speed)
        if self.dt > self.duration:
            raise ConfigError(f"SimConfig.dt ({self.dt} s) is longer than the run ({self.duration} s)")
        steps = self.duration / self.dt
        if steps > MAX_STEPS:
            raise ConfigError(
                f"SimConfig: {self.duration:g} s at dt = {self.dt:g} s is {steps:.3g} control steps; at most "
                f"{MAX_STEPS:.0e} are allowed (about 1.5 kB of memory each): shorten the run or lengthen dt"
            )
        if self.substeps > MAX_SUBSTEPS or steps * self.substeps > MAX_SUBSTEPS:
            raise ConfigError(
                f"SimConfig: {steps:.3g} steps of {self.substeps} sub-steps is more than the "
                f"{MAX_SUBSTEPS:.0e} plant sub-steps allowed"
            )

    @property
    def steps(self) -> int:
        """Number of control steps in the run."""
        return round(self.duration / self.dt)

    def times(self) -> np.ndarray:
        """Control instants t_k = k dt, k = 0 .. steps - 1 [s]."""
        return np.arange(self.steps) * self.dt


class Snapshot(NamedTuple):
    """The state of a simulation after its latest step (frozen; safe to hand to another thread)."""

    step: int
    """Number of control steps taken."""
    t: float
    """Simulation time [s]."""
    q: tuple[float, ...]
    """Joint positions [rad]."""
    v: tuple[float, ...]
    """Joint velocities [rad/s]."""
    q_des: tuple[float, ...]
    """Reference positions at t [rad]."""
    tau: tuple[float, ...]
    """Last applied torque [N m]."""
    delta: tuple[float, ...]
    """True lumped uncertainty of the last step [rad/s^2]."""
    delta_hat: tuple[float, ...]
    """Observer estimate the last step used [rad/s^2]."""
    s: tuple[float, ...]
    """Sliding variable of the last step [rad/s]."""


def make_reference(model: RobotModel, config: SimConfig, q_seed=None) -> Reference:
    """The joint references of config.task on the control instants of config (IK; may raise).

    The IK seed (and posture, for a redundant arm) is `q_seed`, else config.posture, else the
    default arm's elbow-up seed.
    """
    t = config.times()
    if isinstance(config.task, JointTask):
        if len(config.task.center) != model.n:
            raise ConfigError(f"the joint task has {len(config.task.center)} joints, the arm has {model.n}")
        return Reference(t, *config.task.sample(t))
    seed = q_seed if q_seed is not None else (config.posture if config.posture is not None else DEFAULT_SEED)
    return joint_reference(model, config.task, t, seed)


class Simulation:
    """One closed loop, stepped by the caller (`step`) or run to the end (`run`).

    The same config (and reference) always gives the same log: nothing here is random.
    """

    def __init__(
        self,
        config: SimConfig,
        model: RobotModel | None = None,
        reference: Reference | None = None,
    ) -> None:
        self.model = model if model is not None else RobotModel()
        n = self.model.n
        if len(config.initial_offset) != n:
            raise ConfigError(
                f"SimConfig.initial_offset has {len(config.initial_offset)} entries, the arm has {n} joints"
            )
        if config.plant.disturbance.n != n:
            raise ConfigError(f"the disturbance acts on {config.plant.disturbance.n} joints, the arm has {n}")
        if reference is None:
            reference = make_reference(self.model, config)
        elif len(reference.t) < config.steps or (
            len(reference.t) > 1 and not math.isclose(float(reference.t[1] - reference.t[0]), config.dt)
        ):
            raise ConfigError("the reference does not match the config's time grid")
        self.reference = reference
        self._ref_q = reference.q.tolist()
        self._ref_v = reference.v.tolist()
        self._ref_a = reference.a.tolist()
        sub_t = np.arange(config.steps * config.substeps) * (config.dt / config.substeps)
        self._waves = config.plant.disturbance.waves(sub_t).tolist()
        self.uses_observer = CONTROLLERS[config.controller].uses_observer
        """Whether the estimate feeds the control law (the USOSMO-SMC)."""
        self._zeros = [0.0] * n
        self._set_config(config)
        self.reset()

    def reset(self) -> None:
        """Back to t = 0: q = q_des(0) + initial_offset, v = 0, observer at rest; empties the log."""
        n = self.model.n
        self.k = 0
        """Index of the next control step."""
        self._q = [a + b for a, b in zip(self._ref_q[0], self.config.initial_offset)]
        self._v = [0.0] * n
        self.x2_hat = [0.0] * n
        """Observer's velocity estimate [rad/s]."""
        self.delta_hat = [0.0] * n
        """Observer's lumped-uncertainty estimate [rad/s^2]."""
        self.log = RunLog(n, self.config.controller, has_estimate=self.uses_observer)
        """Everything logged since the last reset."""
        self.observer_restarts = 0
        """Times the observer beside the SMC blew up and was restarted (its estimate is unused)."""
        self.diverged: SimulationDiverged | None = None
        """Set once the loop has diverged; every later step raises it again."""
        self._last: tuple[list[float], ...] = ([0.0] * n,) * 4

    @property
    def q(self) -> np.ndarray:
        """Joint positions now [rad]."""
        return np.array(self._q)

    @property
    def v(self) -> np.ndarray:
        """Joint velocities now [rad/s]."""
        return np.array(self._v)

    @property
    def t(self) -> float:
        """Current simulation time [s]."""
        return self.k * self.config.dt

    @property
    def done(self) -> bool:
        """Whether every step of the run has been taken."""
        return self.k >= self.config.steps

    def configure(self, config: SimConfig) -> None:
        """Take new gains and plant settings between two steps (the time grid must not change)."""
        fixed = ("controller", "dt", "duration", "substeps", "task", "posture", "initial_offset")
        changed = [f for f in fixed if getattr(config, f) != getattr(self.config, f)]
        if changed or config.plant.disturbance != self.config.plant.disturbance:
            raise ConfigError(
                f"{', '.join(changed) or 'the disturbance shape'} change only with a new Simulation"
            )
        self._set_config(config)

    def _set_config(self, config: SimConfig) -> None:
        """Keep config and the constants the step derives from it (computed once, not per step)."""
        self.config = config
        g, pl, ob = config.smc, config.plant, config.observer
        n = self.model.n
        c, b = (pl.coulomb, pl.viscous) if pl.friction else (0.0, 0.0)
        smc, obs = g.per_joint(n), ob.per_joint(n)
        dt = config.dt
        K = np.broadcast_to(switching_gain(config.controller, g), (n,))
        alpha = obs["alpha"]
        # Per joint: beta, gamma, width, K, alpha, 2 alpha, 1.5 alpha^2, dt pi1, dt pi2.
        self._gains = tuple(
            zip(smc["beta"], smc["gamma"], smc["boundary_layer"], K.tolist(), alpha,
                [2.0 * a for a in alpha], [1.5 * a * a for a in alpha],
                [dt * x for x in obs["pi1"]], [dt * x for x in obs["pi2"]])
        )  # fmt: skip
        self._constants = (
            dt,
            self.uses_observer,
            1.0 / (1.0 + pl.uncertainty),
            config.substeps,
            dt / config.substeps,
            config.max_speed,
        )
        scale = pl.scale().tolist()
        self._plant_constants = (
            [pl.disturbance_scale * x for x in scale],
            pl.disturbance.exponent,
            pl.disturbance.position_gains,
            [c * x for x in scale],
            [b * x for x in scale],
        )

    def step(self) -> None:
        """Advance one control step and log it; raises SimulationDiverged when the loop blows up."""
        self.advance(1)

    def advance(self, count: int) -> None:
        """Take `count` control steps (fewer if the run ends); raises SimulationDiverged.

        The loop is `_kernel.advance_for(n)`: the steps above written out with every joint unrolled
        into local variables, which for a few joints halves the interpreter's work per step.
        """
        advance_for(self.model.n)(self, count)

    def _diverge(self, t: float, v: list[float]) -> None:
        bound = self.config.max_speed
        joint = next(j for j, x in enumerate(v) if not abs(x) < bound)
        value = v[joint]
        what = (
            "a non-finite speed" if not math.isfinite(value) else f"|v| = {abs(value):.3g} rad/s > {bound:g}"
        )
        self.diverged = SimulationDiverged(
            f"{self.config.controller} diverged at t = {t:.4f} s: joint {joint + 1} reached {what}",
            t=t,
            joint=joint,
            value=value,
        )
        raise self.diverged

    def _diverge_observer(self, t: float, delta_hat: list[float]) -> None:
        joint = next(j for j, x in enumerate(delta_hat) if not abs(x) < OBSERVER_BOUND)
        value = delta_hat[joint]
        self.diverged = SimulationDiverged(
            f"the observer of the {self.config.controller} run diverged at t = {t:.4f} s: joint "
            f"{joint + 1}'s estimate reached {value:.3g} rad/s^2 (lower pi1, pi2)",
            t=t,
            joint=joint,
            value=value,
        )
        raise self.diverged

    def run(self) -> RunLog:
        """Step to the end of the run and return the log."""
        self.advance(self.config.steps - self.k)
        return self.log

    def snapshot(self) -> Snapshot:
        """The current state, for display."""
        k = min(self.k, self.config.steps - 1)
        tau, delta, delta_hat, s = self._last
        return Snapshot(
            self.k,
            self.t,
            tuple(self._q),
            tuple(self._v),
            tuple(self._ref_q[k]),
            tuple(tau),
            tuple(delta),
            tuple(delta_hat),
            tuple(s),
        )
