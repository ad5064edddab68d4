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

The arithmetic of each step is `laws` (compiled, shared with the batch), around two pinocchio calls
(rnea for the controller, aba for the plant); the state is held as (n, 1) columns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from . import _validate as check
from . import laws
from .controllers import CONTROLLERS, REGISTRY, SmcGains
from .errors import ConfigError, SimulationDiverged
from .external import Kick, Push, kick_torques
from .ik import DEFAULT_SEED, joint_reference
from .log import RunLog
from .model import RobotModel
from .observer import ObserverGains
from .plant import PlantSettings
from .real_arm import VELOCITIES, RealArmSettings
from .reference import Reference
from .trajectory import CartesianTask, JointTask

ControllerName = str
"""A key of `controllers.REGISTRY` (SimConfig checks it): "smc", "usosmo", "sta"."""

MAX_STEPS = 2_000_000
"""Longest run, in control steps (2000 s at 1 ms, 200 s at 0.1 ms). A run holds about 1.5 kB per
control step at its peak (the reference, the logs, the IK's work arrays: measured 430 MB for 2e5
steps), so the longest takes about 3 GB."""
MAX_SUBSTEPS = 10_000_000
"""Longest run, in plant sub-steps (`substeps` per control step)."""


TIME_GRID = ("dt", "duration", "substeps", "task", "posture")
"""The SimConfig fields that fix a run's time grid and its joint reference: they change only with
a new Simulation (`Simulation.configure` refuses them), the live run restarts when one changes, and
a batch's variants share them."""


@dataclass(frozen=True)
class SimConfig:
    """Everything a run depends on. Defaults are the letter's (Table 1, section 5, docs/letter.md)."""

    controller: ControllerName = "usosmo"
    """Which law closes the loop: "smc" (eq. 12), "usosmo" (eq. 9) or "sta" (super-twisting)."""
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
    arm: RealArmSettings = field(default_factory=RealArmSettings)
    """Actuator lag, torque limits, delay and sensors (`real_arm`; all off: the letter's ideal loop)."""
    task: CartesianTask | JointTask = field(default_factory=CartesianTask)
    """The end-effector path, or a joint-space task."""
    kicks: tuple[Kick, ...] = ()
    """Torque impulses on the true plant during the run (`external.Kick`)."""

    def __post_init__(self) -> None:
        if not isinstance(self.controller, str) or self.controller not in CONTROLLERS:
            raise ConfigError(
                f"SimConfig.controller must be one of {', '.join(CONTROLLERS)}, got {self.controller!r}"
            )
        if not isinstance(self.task, (CartesianTask, JointTask)):
            raise ConfigError(f"SimConfig.task must be a CartesianTask or a JointTask, got {self.task!r}")
        if self.posture is not None:
            check.numbers("SimConfig", "posture", self.posture)
        if not isinstance(self.kicks, tuple) or not all(isinstance(k, Kick) for k in self.kicks):
            raise ConfigError(f"SimConfig.kicks must be a tuple of Kick, got {self.kicks!r}")
        sections = (
            ("smc", SmcGains),
            ("observer", ObserverGains),
            ("plant", PlantSettings),
            ("arm", RealArmSettings),
        )
        for name, kind in sections:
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


def step_params(config: SimConfig, n: int, effort: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """What `laws` needs of a config, by `laws.PARAMS` name, each (n,) or a number (computed once).
    `effort`: the arm's effort limits [N m] (the torque limit is a multiple of them; None: none)."""
    g, pl, ob, arm = config.smc, config.plant, config.observer, config.arm
    smc, obs = g.per_joint(n), ob.per_joint(n)
    c, b = (pl.coulomb, pl.viscous) if pl.friction else (0.0, 0.0)
    scale = pl.scale()
    dt = config.dt
    law = CONTROLLERS[config.controller]
    reaching = "exponential" if law.twisting else g.reaching  # (the super-twisting SMC's terms are its own)
    return {
        "beta": np.asarray(smc["beta"]),
        "gamma": np.asarray(smc["gamma"]) if reaching == "exponential" else np.asarray(0.0),
        "power": np.asarray(g.reaching_power if reaching == "power" else 0.0),
        "pd": np.asarray(1.0 if law.computed_torque else 0.0),
        "kp": np.asarray(smc["omega_n"]) ** 2,
        "kdv": 2.0 * np.asarray(smc["zeta"]) * np.asarray(smc["omega_n"]),
        "width": np.asarray(smc["boundary_layer"]),
        "K": np.broadcast_to(law.switch_gain(g), (n,)),
        "uses": np.asarray(1.0 if law.uses_observer else 0.0),
        "kd": pl.disturbance_scale * scale,
        "pgain": np.asarray(pl.disturbance.position_gains, dtype=float),
        "exponent": np.asarray(float(pl.disturbance.exponent)),
        "coulomb": c * scale,
        "viscous": b * scale,
        "inv_1u": np.asarray(1.0 / (1.0 + pl.uncertainty)),
        "alpha": np.asarray(obs["alpha"]),
        "k1": dt * np.asarray(obs["pi1"]),
        "k2": dt * np.asarray(obs["pi2"]),
        "lambda1": np.asarray(smc["lambda1"]) if law.twisting else np.asarray(0.0),
        "lambda2_dt": dt * np.asarray(smc["lambda2"]) if law.twisting else np.asarray(0.0),
        "switching": np.asarray(laws.SWITCHINGS[g.switching]),
        **_arm_params(arm, dt / config.substeps, dt, n, effort),
    }


def _arm_params(arm: RealArmSettings, h: float, dt: float, n: int, effort) -> dict[str, np.ndarray]:
    """The real arm's rows of the params (`real_arm`): each off is the ideal loop's value."""
    limit = np.full(n, math.inf)
    if arm.torque_limit > 0:
        if effort is None or len(effort) != n or not np.all(np.asarray(effort) > 0):
            raise ConfigError(
                "a torque limit needs the arm's effort limits (> 0 on every joint, from its URDF)"
            )
        limit = arm.torque_limit * np.asarray(effort, dtype=float)
    return {
        "lag": np.asarray(1.0 - math.exp(-h / arm.actuator_lag) if arm.actuator_lag > 0 else 1.0),
        "limit": limit,
        "qstep": np.asarray(arm.encoder_step()),
        "vel": np.asarray(float(VELOCITIES.index(arm.velocity))),
        "valpha": np.asarray(1.0 - math.exp(-2.0 * math.pi * arm.velocity_cutoff * dt)),
        "inv_dt": np.asarray(1.0 / dt),
        "noise": np.asarray(arm.position_noise),
    }


def measurement_noise(config: SimConfig, n: int) -> np.ndarray:
    """Standard normal draws for each control step's measured positions, (steps, n), from the
    config's seed (zeros without position noise): the same seed gives the same noise."""
    if config.arm.position_noise == 0:
        return np.zeros((1, n))
    return np.random.default_rng(int(config.arm.noise_seed)).standard_normal((config.steps, n))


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
        sub_t = np.arange(config.steps * config.substeps) * (config.dt / config.substeps)
        self._waves = config.plant.disturbance.waves(sub_t)
        self.uses_observer = CONTROLLERS[config.controller].uses_observer
        """Whether the estimate feeds the control law (the USOSMO-SMC)."""
        self._ref = np.stack([reference.q, reference.v, reference.a])  # (3, N, n), as laws take it
        self._work = np.zeros((laws.WORK_ROWS, n, 1))
        self._real = not config.arm.ideal
        """Whether the log keeps the measured signals and the applied torque (REAL_BLOCKS)."""
        self._row = np.zeros(1 + len(laws.ROW_BLOCKS + (laws.REAL_BLOCKS if self._real else ())) * n)
        self.push: Push | None = None
        """A spring pulling the end effector (the live run's push), or None; read every step."""
        self.push_force = np.zeros(3)
        """The push's force at the last step [N] (for drawing it)."""
        self._set_config(config)
        self.reset()

    def reset(self) -> None:
        """Back to t = 0: q = q_des(0) + initial_offset, v = 0, observer at rest; empties the log."""
        n = self.model.n
        self.k = 0
        """Index of the next control step."""
        self._state = np.zeros((laws.STATE_ROWS, n, 1))
        """q, v, x2_hat, delta_hat, ... as (n, 1) columns (the layout of `laws`)."""
        self._state[[laws.TA, laws.QMP]] = np.nan  # (set by the first step)
        self._commands: list[np.ndarray] = []
        """The last `delay` torque commands, oldest first (the actuator's queue)."""
        self._state[laws.Q, :, 0] = self.reference.q[0] + np.asarray(self.config.initial_offset, dtype=float)
        self.log = RunLog(n, self.config.controller, has_estimate=self.uses_observer, real=self._real)
        """Everything logged since the last reset."""
        self.observer_restarts = 0
        """Times the observer beside the SMC blew up and was restarted (its estimate is unused)."""
        self.diverged: SimulationDiverged | None = None
        """Set once the loop has diverged; every later step raises it again."""
        self._last: tuple[np.ndarray, ...] = (np.zeros(n),) * 4
        self._last_row: np.ndarray | None = None
        """The last step's log row, until a snapshot splits it into `_last`."""
        self._live_kicks: dict[int, np.ndarray] = {}
        """Kicks given during the run (`kick`), by control step."""
        self._ext_set = False
        """Whether the EXT row holds a nonzero torque from the last step."""
        self._kicks = dict(self._config_kicks)

    @property
    def q(self) -> np.ndarray:
        """Joint positions now [rad]."""
        return self._state[laws.Q, :, 0].copy()

    @property
    def v(self) -> np.ndarray:
        """Joint velocities now [rad/s]."""
        return self._state[laws.V, :, 0].copy()

    @property
    def x2_hat(self) -> np.ndarray:
        """Observer's velocity estimate now [rad/s]."""
        return self._state[laws.X2, :, 0].copy()

    @property
    def delta_hat(self) -> np.ndarray:
        """Observer's lumped-uncertainty estimate now [rad/s^2]."""
        return self._state[laws.DH, :, 0].copy()

    @property
    def tau_ext(self) -> np.ndarray:
        """The external torque of the last step taken (a kick or a push; zeros without) [N m]."""
        return self._work[laws.EXT, :, 0].copy() if self.k else np.zeros(self.model.n)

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
        fixed = ("controller", *TIME_GRID, "initial_offset")  # (and where the run started from)
        changed = [f for f in fixed if getattr(config, f) != getattr(self.config, f)]
        if changed or config.plant.disturbance != self.config.plant.disturbance:
            raise ConfigError(
                f"{', '.join(changed) or 'the disturbance shape'} change only with a new Simulation"
            )
        self._set_config(config)

    def _set_config(self, config: SimConfig) -> None:
        """Keep config and the params array the laws take (computed once, not per step)."""
        n = self.model.n
        if hasattr(self, "_real") and (not config.arm.ideal) != self._real:
            raise ConfigError(
                "the real arm's effects go on or off only with a new Simulation (its log's columns)"
            )
        self._config_kicks = kick_torques(config.kicks, n, config.dt, config.steps)
        params = laws.pack_params(step_params(config, n, self.model.effort_limits), n, 1)
        self.config = config
        self._params = params
        self._noise = measurement_noise(config, n)
        if hasattr(self, "_live_kicks"):
            self._merge_kicks()

    def _merge_kicks(self) -> None:
        kicks = dict(self._config_kicks)
        for k, tau in self._live_kicks.items():
            kicks[k] = kicks[k] + tau if k in kicks else tau
        self._kicks = kicks

    def kick(self, joint: int | None, impulse: float) -> None:
        """A torque impulse [N m s] on joint `joint` (from 1; None for all) over the next step."""
        tau = Kick(self.t, joint, impulse).torque(self.model.n, self.config.dt)
        if self.k < self.config.steps:
            # Kicks on steps already taken are in the log; only the coming ones are kept.
            self._live_kicks = {i: x for i, x in self._live_kicks.items() if i >= self.k}
            prev = self._live_kicks.get(self.k)
            self._live_kicks[self.k] = tau if prev is None else prev + tau
            self._merge_kicks()

    def resume_from(self, k: int) -> None:
        """Go back to the start of control step k (0 <= k <= the steps taken), as the log holds it,
        and forget the later steps: the run continues from there (with the settings now in force;
        with the same settings, it repeats the forgotten steps to the bit)."""
        if isinstance(k, bool) or not isinstance(k, int) or not 0 <= k <= len(self.log):
            raise ConfigError(f"can resume from a step 0 .. {len(self.log)}, got {k!r}")
        if k == len(self.log):
            return
        row = self.log.rows(k, k + 1)[0]
        c = self.log.columns
        for index, block in (
            (laws.Q, "q"),
            (laws.V, "v"),
            (laws.X2, "x2"),
            (laws.DH, "delta_hat"),
            (laws.NU, "nu"),
        ):
            self._state[index, :, 0] = row[c(block)]
        # The real arm's actuator and filter start again from there (their state is not logged).
        self._state[[laws.TA, laws.QMP], :, 0] = np.nan
        self._state[laws.VF, :, 0] = self._state[laws.V, :, 0]
        self._commands.clear()
        self._last_row = None
        if k > 0:
            prev = self.log.rows(k - 1, k)[0]
            self._last = tuple(prev[c(b)].copy() for b in ("tau", "delta", "delta_hat", "s"))
        else:
            self._last = (np.zeros(self.model.n),) * 4
        self.log = self.log.head(k)
        self.k = k
        self.diverged = None
        self._live_kicks = {i: tau for i, tau in self._live_kicks.items() if i < k}
        self._merge_kicks()

    def adopt(self, log: RunLog) -> None:
        """Take a recorded log of this controller, arm and time grid as the steps taken so far, and
        go on from its last row (`resume_from`): a replayed recording continues from its end."""
        if log.controller != self.config.controller or log.n != self.model.n or log.real != self._real:
            raise ConfigError(
                f"a log of {log.controller} for {log.n} joints is not this run's ({self.config.controller}, "
                f"{self.model.n} joints)"
            )
        if not 0 < len(log) <= self.config.steps:
            raise ConfigError(f"a log of {len(log)} rows does not fit a run of {self.config.steps} steps")
        self.log = log
        self.k = len(log)
        self.resume_from(len(log) - 1)

    def step(self) -> None:
        """Advance one control step and log it; raises SimulationDiverged when the loop blows up."""
        self.advance(1)

    def advance(self, count: int) -> None:
        """Take `count` control steps (fewer if the run ends); raises SimulationDiverged."""
        if self.diverged is not None:
            raise self.diverged
        cfg = self.config
        dt, n_sub, max_speed = cfg.dt, cfg.substeps, cfg.max_speed
        h = dt / n_sub
        ref, waves, state, params, work = self._ref, self._waves, self._state, self._params, self._work
        measure, control, plant_input, integrate, observe = (
            laws.measure,
            laws.control,
            laws.plant_input,
            laws.integrate,
            laws.observe,
        )
        rnea, aba = self.model.rnea, self.model.aba
        # (n,) views of the columns pinocchio reads.
        q, v, delta_hat = state[laws.Q, :, 0], state[laws.V, :, 0], state[laws.DH, :, 0]
        a_cmd, tau_eff = work[laws.A, :, 0], work[laws.TE, :, 0]
        q0, v0 = work[laws.Q0, :, 0], work[laws.V0, :, 0]
        q_meas, v_meas = work[laws.QM, :, 0], work[laws.VM, :, 0]
        noise = self._noise
        noisy = len(noise) > 1
        delay, commands = int(cfg.arm.delay), self._commands
        ext, kicks, push, model = work[laws.EXT, :, 0], self._kicks, self.push, self.model
        ext_set = self._ext_set
        row = self._row
        append = self.log.append
        k = self.k
        stop = min(k + count, cfg.steps)
        try:
            while k < stop:
                # 0. External torque on the true plant (external.py): a kick at this step, a push.
                kicked = kicks.get(k) if kicks else None
                if push is not None:
                    pulled, self.push_force = push.force(model, q, v)
                    ext[:] = pulled if kicked is None else pulled + kicked
                    ext_set = True
                elif kicked is not None:
                    ext[:] = kicked
                    ext_set = True
                elif ext_set:
                    ext[:] = 0.0
                    ext_set = False
                # 1. What the controller reads (real_arm: exact by default), then the law (eq. 9 or
                # 12): a_cmd and s, and tau = rnea(q_meas, v_meas, a_cmd), which reaches the
                # actuator `delay` control periods later (the first command until then).
                measure(noise[k] if noisy else noise[0], state, params, work)
                control(k, ref, state, params, work)
                tau = rnea(q_meas, v_meas, a_cmd)
                cmd = tau
                if delay:  # (the queue holds the last delay + 1 commands, the oldest first)
                    commands.append(tau)
                    while len(commands) > delay + 1:  # (also when the delay was just shortened)
                        commands.pop(0)
                    cmd = commands[0]
                elif commands:
                    commands.clear()
                # 2. True plant, semi-implicit Euler sub-steps with tau held (docs/letter.md §1).
                ok = True
                for i in range(n_sub):
                    plant_input(waves[k * n_sub + i], tau, cmd, state, params, work)
                    ok = integrate(state, aba(q, v, tau_eff), h, max_speed) and ok
                if not ok:
                    speeds = v.tolist()
                    q[:], v[:] = q0, v0  # the state stays the last sane one
                    self._diverge((k + 1) * dt, speeds)
                # 3. True lumped uncertainty; 4. observer (eq. 4-5, sign fixed) on the measured v.
                if not observe(state, params, work, dt, k * dt, row):
                    if self.uses_observer:
                        self._diverge_observer((k + 1) * dt, delta_hat.tolist())
                    # It only runs beside the SMC: restart it from the measured state, keep the run.
                    state[laws.X2] = state[laws.V]
                    state[laws.DH] = 0.0
                    self.observer_restarts += 1
                append(row)  # (copied into the log's open buffer)
                k += 1
        finally:
            self._ext_set = ext_set
            if k > self.k:  # tau, delta, delta_hat and s of the last step taken
                self._last_row = row.copy()  # (split into those when a snapshot asks: not per call)
            self.k = k

    def _diverge(self, t: float, v: list[float]) -> None:
        bound = self.config.max_speed
        joint = next(j for j, x in enumerate(v) if not abs(x) < bound)
        value = v[joint]
        what = (
            "a non-finite speed" if not math.isfinite(value) else f"|v| = {abs(value):.3g} rad/s > {bound:g}"
        )
        who = REGISTRY[self.config.controller].label
        self.diverged = SimulationDiverged(
            f"{who} diverged at t = {t:.4f} s: joint {joint + 1} reached {what}",
            t=t,
            joint=joint,
            value=value,
        )
        raise self.diverged

    def _diverge_observer(self, t: float, delta_hat: list[float]) -> None:
        joint = next(j for j, x in enumerate(delta_hat) if not abs(x) < laws.OBSERVER_BOUND)
        value = delta_hat[joint]
        who = REGISTRY[self.config.controller].label
        self.diverged = SimulationDiverged(
            f"the observer of the {who} run diverged at t = {t:.4f} s: joint "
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
        if self._last_row is not None:
            n, row = self.model.n, self._last_row
            self._last = tuple(row[1 + i * n : 1 + (i + 1) * n].copy() for i in (2, 3, 4, 5))
            self._last_row = None
        tau, delta, delta_hat, s = self._last
        return Snapshot(
            self.k,
            self.t,
            tuple(self._state[laws.Q, :, 0].tolist()),
            tuple(self._state[laws.V, :, 0].tolist()),
            tuple(self.reference.q[k].tolist()),
            tuple(tau.tolist()),
            tuple(delta.tolist()),
            tuple(delta_hat.tolist()),
            tuple(s.tolist()),
        )
