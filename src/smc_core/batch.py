"""Batched simulation: B variants of one closed loop stepped together, vectorised over the batch.

Each variant is a full SimConfig; they may differ in gains, observer gains, plant (model error,
disturbance scale, friction), the real arm's effects (`real_arm`), initial offset and controller,
and must share the time grid (dt, duration, substeps, task), the divergence bound and the noise's
seed. The arithmetic is the single run's
(`simulation.py`: the same control law, the same semi-implicit Euler sub-steps, the same observer
step), on arrays of shape (n, B), with pinocchio's `rneaInParallel` / `abaInParallel` for the
dynamics. A variant that diverges is marked with its time and frozen; the others go on.

Metrics are accumulated online over t >= STEADY_STATE_FROM (no per-step log is kept unless
`record=True`), with the same definitions as `metrics.summarize`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from . import batch_laws, laws
from .errors import ConfigError
from .external import kick_torques
from .metrics import METRICS, STEADY_STATE_FROM
from .model import RobotModel
from .reference import Reference
from .simulation import TIME_GRID, SimConfig, make_reference, measurement_noise, step_params

METRIC_NAMES = (
    "rms_error_joint",
    "max_error_joint",
    "rms_error_cartesian",
    "torque_tv_per_s",
    "rms_estimation_error",
)
"""Per-variant metrics, as in metrics.json (rms_estimation_error for every variant here)."""
METRIC_LABELS = {name: METRICS[name].title for name in METRIC_NAMES}
"""Each metric in words, with its unit (for axes and menus): `metrics.METRICS`'."""
METRIC_BY_LABEL = {label: name for name, label in METRIC_LABELS.items()}
"""Each metric's name by its words (what a menu of METRIC_LABELS gives back)."""


def _rows(rows: int, n: int, B: int) -> np.ndarray:
    """A laws' array (rows, n, B) of zeros whose every row is an (n, B) Fortran-ordered block, the
    layout pinocchio's batched calls read: they take its rows as they are, without a copy."""
    return np.zeros((rows, B, n)).transpose(0, 2, 1)


class BatchResult(NamedTuple):
    """Outcome of a batch: one entry per variant."""

    metrics: list[dict[str, list[float]]]
    """Steady-state metrics per variant (NaN for a variant that diverged)."""
    diverged: np.ndarray
    """(B,) bool: whether the variant diverged."""
    diverged_at: np.ndarray
    """(B,) time of divergence [s] (NaN where it did not)."""
    steps: int
    """Control steps simulated."""


class BatchSimulation:
    """B closed loops on one arm and one reference, stepped together."""

    def __init__(
        self,
        configs: Sequence[SimConfig],
        model: RobotModel | None = None,
        reference: Reference | None = None,
        *,
        record: bool = False,
        threads: int = 1,
        t_from: float = STEADY_STATE_FROM,
    ) -> None:
        if not configs:
            raise ConfigError("a batch needs at least one variant")
        first = configs[0]
        shared = (*TIME_GRID, "max_speed")  # (one divergence bound for the whole batch)
        for i, cfg in enumerate(configs):
            for name in shared:
                if getattr(cfg, name) != getattr(first, name):
                    raise ConfigError(
                        f"variant {i} has another {name} than variant 0: a batch shares its time grid"
                    )
            if cfg.plant.disturbance != first.plant.disturbance:
                raise ConfigError(f"variant {i} has another disturbance shape than variant 0")
            if cfg.arm.noise_seed != first.arm.noise_seed:
                raise ConfigError(
                    f"variant {i} has another noise seed than variant 0: a batch shares its noise"
                )
        self.model = model if model is not None else RobotModel()
        n, B = self.model.n, len(configs)
        for i, cfg in enumerate(configs):
            if len(cfg.initial_offset) != n:
                raise ConfigError(
                    f"variant {i}: initial_offset has {len(cfg.initial_offset)} entries, the arm {n}"
                )
        self.configs = list(configs)
        self.reference = reference if reference is not None else make_reference(self.model, first)
        self.threads = threads
        self.record = record
        self.t_from = t_from
        dt, n_sub = first.dt, first.substeps
        self.dt, self.n_sub, self.steps_total = dt, n_sub, first.steps
        # The laws' params, one column per variant (the single run's, side by side).
        per_variant = [step_params(c, n, self.model.effort_limits) for c in configs]
        self._params = laws.pack_params(
            {
                name: np.stack(
                    [np.broadcast_to(np.asarray(p[name], dtype=float), (n,)) for p in per_variant], axis=1
                )
                for name in laws.PARAMS
            },
            n,
            B,
        )
        dist = first.plant.disturbance
        sub_t = np.arange(first.steps * n_sub) * (dt / n_sub)
        self._waves = dist.waves(sub_t)  # (steps * n_sub, n)
        self._max_speed = first.max_speed
        self._ref = np.stack([self.reference.q, self.reference.v, self.reference.a])
        self._work = _rows(laws.WORK_ROWS, n, B)
        self._no_row = np.zeros(0)
        # The real arm (real_arm): the position noise (one draw per step, each variant's size), and
        # each variant's delay, served from the last commands.
        self._noise = measurement_noise(max(configs, key=lambda c: c.arm.position_noise), n)
        self._delays = np.array([int(c.arm.delay) for c in configs])
        self._history = np.zeros((int(self._delays.max()) + 1, n, B))
        # External torques: each variant's kicks, as (n, B) columns by control step.
        self._kicks: dict[int, np.ndarray] = {}
        for col, c in enumerate(configs):
            for k, tau in kick_torques(c.kicks, n, dt, first.steps).items():
                self._kicks.setdefault(k, np.zeros((n, B)))[:, col] += tau
        self._offsets = np.array([c.initial_offset for c in configs], dtype=float).T  # (n, B)
        self._ee_des = self.model.ee_positions(self.reference.q[: first.steps])
        self._fk = self.model.fk_tables()
        self._ee = np.zeros((3, B))
        self._buf = {k: np.zeros((n, B), order="F") for k in ("tau", "acc")}  # (what pinocchio writes)
        self.B = B
        self.reset()

    def reset(self) -> None:
        """All variants back to t = 0 (q = q_des(0) + their offsets, v = 0, observers at rest)."""
        n, B = self.model.n, self.B
        self.k = 0
        self._state = _rows(laws.STATE_ROWS, n, B)
        """q, v, x2_hat, delta_hat, ... of every variant (the layout of `laws`)."""
        self._state[[laws.TA, laws.QMP]] = np.nan  # (set by the first step)
        self._state[laws.Q] = self.reference.q[0][:, None] + self._offsets
        self.active = np.ones(B, dtype=bool)
        self._all_active = True
        self.diverged_at = np.full(B, np.nan)
        self._acc = np.zeros((batch_laws.ACC_ROWS, n, B))
        self._cart = np.zeros((3, B))
        self._count = 0
        self._t_first = self._t_last = math.nan
        self.log: dict[str, list[np.ndarray]] = {k: [] for k in ("q", "tau", "delta", "delta_hat", "s")}

    @property
    def t(self) -> float:
        """Simulation time [s]."""
        return self.k * self.dt

    @property
    def q(self) -> np.ndarray:
        """Joint positions now, (n, B) [rad]."""
        return self._state[laws.Q]

    @property
    def v(self) -> np.ndarray:
        """Joint velocities now, (n, B) [rad/s]."""
        return self._state[laws.V]

    @property
    def delta_hat(self) -> np.ndarray:
        """The observers' estimates now, (n, B) [rad/s^2]."""
        return self._state[laws.DH]

    def step(self) -> None:
        """One control step of every active variant: the single run's laws, on all columns at once."""
        k, dt, n_sub = self.k, self.dt, self.n_sub
        state, work, params, b = self._state, self._work, self._params, self._buf
        before = state.copy()  # a variant that stops here keeps its last sane state
        active = self.active

        # 0. External torque on the true plant (only kicks: a batch has no push).
        if self._kicks:
            work[laws.EXT] = self._kicks.get(k, 0.0)
        # 1. What the controllers read (real_arm), the laws (eq. 9 or 12), rnea on the measurement.
        noise = self._noise
        laws.measure(noise[k] if len(noise) > 1 else noise[0], state, params, work)
        laws.control(k, self._ref, state, params, work)
        self.model.rnea_batch(work[laws.QM], work[laws.VM], work[laws.A], b["tau"], self.threads)
        cmd = b["tau"]
        if len(self._history) > 1:  # each variant's command of `delay` steps ago (the first until then)
            size = len(self._history)
            self._history[k % size] = b["tau"]
            rows = (k - np.minimum(self._delays, k)) % size
            cmd = np.ascontiguousarray(self._history[rows, :, np.arange(self.B)].T)

        # 2. True plant, semi-implicit Euler sub-steps with tau held.
        h = dt / n_sub
        sane = True
        for i in range(n_sub):
            laws.plant_input(self._waves[k * n_sub + i], b["tau"], cmd, state, params, work)
            self.model.aba_batch(state[laws.Q], state[laws.V], work[laws.TE], b["acc"], self.threads)
            sane = laws.integrate(state, b["acc"], h, self._max_speed) and sane

        # 3. True lumped uncertainty; 4. observer (eq. 4-5, sign fixed).
        laws.observe(state, params, work, dt, k * dt, self._no_row)

        # Divergence (integrate said some |v| left the sane region): mark and freeze those variants.
        if not sane:
            with np.errstate(invalid="ignore"):
                ok = np.max(np.abs(state[laws.V]), axis=0) < self._max_speed
            newly = active & ~ok
            if newly.any():
                self.diverged_at[newly] = (k + 1) * dt
                active = self.active = active & ok

        q0, tau, delta = work[laws.Q0], work[laws.TAU], work[laws.DELTA]
        t = k * dt
        if t >= self.t_from:
            self._accumulate(t, q0, tau, delta, before[laws.DH], active)
        if self.record:
            for name, value in (
                ("q", q0),
                ("tau", tau),
                ("delta", delta),
                ("delta_hat", before[laws.DH]),
                ("s", work[laws.S]),
            ):
                self.log[name].append(value.copy())
        if not sane or not self._all_active:
            self._all_active = bool(active.all())
            state[:, :, ~active] = before[:, :, ~active]
        self.k = k + 1

    def _accumulate(
        self,
        t: float,
        q: np.ndarray,
        tau: np.ndarray,
        delta: np.ndarray,
        delta_hat: np.ndarray,
        active: np.ndarray,
    ) -> None:
        """Add one step to the online metrics (delta_hat: the estimate the controller used)."""
        k = self.k
        first = self._count == 0
        batch_laws.accumulate(
            first, self._fk, q, self.reference.q[k], self._ee, self._ee_des[k], tau, delta, delta_hat,
            active, self._acc, self._cart,
        )  # fmt: skip
        if first:
            self._t_first = t
        self._count += 1
        self._t_last = t

    def run(self) -> BatchResult:
        """Step to the end and summarise."""
        while self.k < self.steps_total:
            self.step()
            if not self._all_active and not self.active.any():
                break
        return self.result()

    def result(self) -> BatchResult:
        """The metrics so far (NaN for diverged variants)."""
        acc, count = self._acc, self._count
        span = self._t_last - self._t_first if count > 1 else math.nan
        metrics = []
        e2, emax, tv, d2 = (
            acc[row] for row in (batch_laws.E2, batch_laws.EMAX, batch_laws.TV, batch_laws.D2)
        )
        with np.errstate(invalid="ignore", divide="ignore"):
            rms_e = np.sqrt(e2 / count) if count else np.full_like(e2, np.nan)
            rms_c = np.sqrt(self._cart / count) if count else np.full_like(self._cart, np.nan)
            rms_d = np.sqrt(d2 / count) if count else np.full_like(d2, np.nan)
            tv = tv / span if count > 1 else np.full_like(tv, np.nan)
        arrays = dict(zip(METRIC_NAMES, (rms_e, emax, rms_c, tv, rms_d)))
        for i in range(self.B):
            bad = not self.active[i] or count == 0
            metrics.append(
                {name: [math.nan] * x.shape[0] if bad else x[:, i].tolist() for name, x in arrays.items()}
            )
        return BatchResult(metrics, ~self.active, self.diverged_at.copy(), self.k)
