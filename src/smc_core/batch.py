"""Batched simulation: B variants of one closed loop stepped together, vectorised over the batch.

Each variant is a full SimConfig; they may differ in gains, observer gains, plant (model error,
disturbance scale, friction), initial offset and controller, and must share the time grid (dt,
duration, substeps, task) and the divergence bound. The arithmetic is the single run's
(`simulation.py`: the same control law, the same semi-implicit Euler sub-steps, the same observer
step), on arrays of shape (n, B), with pinocchio's `rneaInParallel` / `abaInParallel` for the
dynamics. A variant that diverges is marked with its time and frozen; the others go on.

Metrics are accumulated online over t >= STEADY_STATE_FROM (no per-step log is kept unless
`record=True`), with the same definitions as `metrics.summarize`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from .controllers import CONTROLLERS, switching_gain
from .errors import ConfigError
from .metrics import STEADY_STATE_FROM
from .model import RobotModel
from .reference import Reference
from .simulation import SimConfig, make_reference

METRIC_NAMES = (
    "rms_error_joint",
    "max_error_joint",
    "rms_error_cartesian",
    "torque_tv_per_s",
    "rms_estimation_error",
)
"""Per-variant metrics, as in metrics.json (rms_estimation_error for every variant here)."""
METRIC_LABELS = {
    "rms_error_joint": "RMS joint error [rad]",
    "max_error_joint": "max joint error [rad]",
    "rms_error_cartesian": "RMS path error [m]",
    "torque_tv_per_s": "torque variation [N m/s]",
    "rms_estimation_error": "observer RMS δ − δ̂ [rad/s²]",
}
"""Each metric in words, with its unit (for axes and menus)."""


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


def _column(values: Sequence[float] | np.ndarray) -> np.ndarray:
    """(1, B): one value per variant."""
    return np.asarray(values, dtype=float)[None, :]


def _matrix(values: Sequence[Sequence[float] | np.ndarray]) -> np.ndarray:
    """(n, B): one value per joint and variant."""
    return np.asarray(values, dtype=float).T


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
        shared = ("dt", "duration", "substeps", "task", "posture", "max_speed")
        for i, cfg in enumerate(configs):
            for name in shared:
                if getattr(cfg, name) != getattr(first, name):
                    raise ConfigError(
                        f"variant {i} has another {name} than variant 0: a batch shares its time grid"
                    )
            if cfg.plant.disturbance != first.plant.disturbance:
                raise ConfigError(f"variant {i} has another disturbance shape than variant 0")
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
        o = [c.observer for c in configs]
        pl = [c.plant for c in configs]
        per = [c.smc.per_joint(n) for c in configs]
        self._beta = _matrix([p["beta"] for p in per])
        self._gamma = _matrix([p["gamma"] for p in per])
        self._width = _matrix([p["boundary_layer"] for p in per])
        self._K = _matrix([np.broadcast_to(switching_gain(c.controller, c.smc), (n,)) for c in configs])
        self._mask = _column([1.0 if CONTROLLERS[c.controller].uses_observer else 0.0 for c in configs])
        self._inv_1u = _column([1.0 / (1.0 + x.uncertainty) for x in pl])
        scale = np.array([x.scale() for x in pl]).T  # (n, B)
        self._kd = _column([x.disturbance_scale for x in pl]) * scale
        self._coulomb = _column([x.coulomb if x.friction else 0.0 for x in pl]) * scale
        self._viscous = _column([x.viscous if x.friction else 0.0 for x in pl]) * scale
        obs = [x.per_joint(n) for x in o]
        self._alpha = _matrix([p["alpha"] for p in obs])
        self._k1 = dt * _matrix([p["pi1"] for p in obs])
        self._k2 = dt * _matrix([p["pi2"] for p in obs])
        dist = first.plant.disturbance
        self._pos_gains = np.asarray(dist.position_gains, dtype=float)[:, None]
        self._exponent = dist.exponent
        sub_t = np.arange(first.steps * n_sub) * (dt / n_sub)
        self._waves = dist.waves(sub_t)  # (steps * n_sub, n)
        self._max_speed = first.max_speed
        self._offsets = np.array([c.initial_offset for c in configs], dtype=float).T  # (n, B)
        self._ee_des = self.model.ee_positions(self.reference.q[: first.steps])
        self._buf = {k: np.zeros((n, B), order="F") for k in ("q", "v", "a", "tau", "acc", "tau_eff")}
        self.B = B
        self.reset()

    def reset(self) -> None:
        """All variants back to t = 0 (q = q_des(0) + their offsets, v = 0, observers at rest)."""
        n, B = self.model.n, self.B
        self.k = 0
        self.q = self.reference.q[0][:, None] + self._offsets
        self.v = np.zeros((n, B))
        self.x2_hat = np.zeros((n, B))
        self.delta_hat = np.zeros((n, B))
        self.active = np.ones(B, dtype=bool)
        self.diverged_at = np.full(B, np.nan)
        self._acc: dict[str, Any] = {
            "count": 0,
            "e2": np.zeros((n, B)),
            "emax": np.zeros((n, B)),
            "c2": np.zeros((3, B)),
            "tv": np.zeros((n, B)),
            "d2": np.zeros((n, B)),
            "t_first": math.nan,
            "t_last": math.nan,
        }
        self._tau_prev: np.ndarray | None = None
        self.log: dict[str, list[np.ndarray]] = {k: [] for k in ("q", "tau", "delta", "delta_hat", "s")}

    @property
    def t(self) -> float:
        """Simulation time [s]."""
        return self.k * self.dt

    def step(self) -> None:
        """One control step of every active variant (the single run's arithmetic, per column)."""
        k, dt, n_sub = self.k, self.dt, self.n_sub
        ref = self.reference
        q0, v0 = self.q, self.v
        b = self._buf
        active = self.active

        # 1. Controller (eq. 9 or 12).
        e_dot = v0 - ref.v[k][:, None]
        s = e_dot + self._beta * (q0 - ref.q[k][:, None])
        width = self._width
        sat = np.clip(s / np.where(width > 0.0, width, 1.0), -1.0, 1.0)
        sw = np.where(width > 0.0, sat, np.sign(s))
        a_cmd = (
            ref.a[k][:, None]
            - self._beta * e_dot
            - self._gamma * s
            - self._K * sw
            - self._mask * self.delta_hat
        )
        b["q"][:] = q0
        b["v"][:] = v0
        b["a"][:] = a_cmd
        self.model.rnea_batch(b["q"], b["v"], b["a"], b["tau"], self.threads)
        tau = b["tau"].copy()

        # 2. True plant, semi-implicit Euler sub-steps with tau held.
        q, v = q0, v0
        h = dt / n_sub
        for i in range(n_sub):
            wave = self._waves[k * n_sub + i][:, None]
            tau_d = self._kd * (wave + self._pos_gains * (np.sign(q) * np.abs(q) ** self._exponent))
            f_r = self._coulomb * np.sign(v) + self._viscous * v
            b["tau_eff"][:] = (tau - tau_d - f_r) * self._inv_1u
            if i:
                b["q"][:] = q
                b["v"][:] = v
            self.model.aba_batch(b["q"], b["v"], b["tau_eff"], b["acc"], self.threads)
            v = v + h * b["acc"]
            q = q + h * v

        # 3. True lumped uncertainty; 4. observer (eq. 4-5, sign fixed).
        delta = (v - v0) / dt - a_cmd
        eps = v0 - self.x2_hat
        mag = np.abs(eps)
        sgn = np.sign(eps)
        alpha = self._alpha
        x2_next = (
            self.x2_hat + dt * (a_cmd + self.delta_hat) + self._k1 * sgn * np.sqrt(mag) * (1.0 + alpha * mag)
        )
        dh_next = self.delta_hat + self._k2 * sgn * (0.5 + mag * (2.0 * alpha + 1.5 * alpha * alpha * mag))

        # Divergence: mark and freeze the variants that left the sane region.
        with np.errstate(invalid="ignore"):
            ok = np.max(np.abs(v), axis=0) < self._max_speed
        newly = active & ~ok
        if newly.any():
            self.diverged_at[newly] = (k + 1) * dt
            active = self.active = active & ok

        t = k * dt
        if t >= self.t_from:
            self._accumulate(t, q0, tau, delta, active)
        if self.record:
            for name, value in (
                ("q", q0),
                ("tau", tau),
                ("delta", delta),
                ("delta_hat", self.delta_hat),
                ("s", s),
            ):
                self.log[name].append(value.copy())

        keep = active[None, :]
        self.q = np.where(keep, q, q0)
        self.v = np.where(keep, v, v0)
        self.x2_hat = np.where(keep, x2_next, self.x2_hat)
        self.delta_hat = np.where(keep, dh_next, self.delta_hat)
        self.k = k + 1

    def _accumulate(
        self, t: float, q: np.ndarray, tau: np.ndarray, delta: np.ndarray, active: np.ndarray
    ) -> None:
        acc = self._acc
        k = self.k
        e = q - self.reference.q[k][:, None]
        acc["count"] += 1
        acc["e2"] += np.where(active, e * e, 0.0)
        acc["emax"] = np.maximum(acc["emax"], np.where(active, np.abs(e), 0.0))
        ce = self.model.ee_positions_batch(q).T - self._ee_des[k][:, None]
        acc["c2"] += np.where(active, ce * ce, 0.0)
        d = delta - self.delta_hat
        acc["d2"] += np.where(active, d * d, 0.0)
        if self._tau_prev is not None:
            acc["tv"] += np.where(active, np.abs(tau - self._tau_prev), 0.0)
        else:
            acc["t_first"] = t
        acc["t_last"] = t
        self._tau_prev = tau

    def run(self) -> BatchResult:
        """Step to the end and summarise."""
        while self.k < self.steps_total:
            self.step()
            if not self.active.any():
                break
        return self.result()

    def result(self) -> BatchResult:
        """The metrics so far (NaN for diverged variants)."""
        acc = self._acc
        count = acc["count"]
        span = acc["t_last"] - acc["t_first"] if count > 1 else math.nan
        metrics = []
        with np.errstate(invalid="ignore", divide="ignore"):
            rms_e = np.sqrt(acc["e2"] / count) if count else np.full_like(acc["e2"], np.nan)
            rms_c = np.sqrt(acc["c2"] / count) if count else np.full_like(acc["c2"], np.nan)
            rms_d = np.sqrt(acc["d2"] / count) if count else np.full_like(acc["d2"], np.nan)
            tv = acc["tv"] / span if count > 1 else np.full_like(acc["tv"], np.nan)
        arrays = dict(zip(METRIC_NAMES, (rms_e, acc["emax"], rms_c, tv, rms_d)))
        for i in range(self.B):
            bad = not self.active[i] or count == 0
            metrics.append(
                {name: [math.nan] * x.shape[0] if bad else x[:, i].tolist() for name, x in arrays.items()}
            )
        return BatchResult(metrics, ~self.active, self.diverged_at.copy(), self.k)
