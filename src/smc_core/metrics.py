"""Pure metric functions over logged arrays, and the per-run summary that `smc-sim run` writes.

Arrays are (N, n): one row per control step, one column per joint or Cartesian axis.
"""

from __future__ import annotations

from typing import TypedDict

import numpy as np

from .errors import ConfigError

STEADY_STATE_FROM = 2.0
"""Steady-state metrics use t >= this [s] (docs/letter.md §4)."""


class Metrics(TypedDict, total=False):
    """A run's steady-state metrics, one value per joint (or Cartesian axis) each: the keys of
    metrics.json's entries and of the batch's variants (`summarize` fills them)."""

    rms_error_joint: list[float]
    """RMS of q - q_des [rad]."""
    max_error_joint: list[float]
    """Largest |q - q_des| [rad]."""
    rms_error_cartesian: list[float]
    """RMS of the end effector's position error, x, y, z [m]."""
    torque_tv_per_s: list[float]
    """Total variation of tau per second, the chattering measure [N m/s]."""
    rms_estimation_error: list[float]
    """RMS of delta - delta_hat, when the observer fed the law [rad/s^2]."""


class Divergence(TypedDict):
    """Where a run blew up: time [s], joint (1-based) and the value it reached."""

    t: float
    joint: int
    value: float | str


class RunMetrics(Metrics, total=False):
    """metrics.json's entry for one controller: the metrics with how they were taken."""

    steps: int
    """Control steps taken."""
    metrics_from_s: float
    """The metrics cover t >= this [s]."""
    diverged: Divergence | None
    note: str
    """Why the metrics are empty (the run ended before metrics_from_s)."""


class LiveMetrics(TypedDict, total=False):
    """The dashboard's metrics over its last few seconds, one value per joint each."""

    rms_error_joint: list[float]
    """[rad]"""
    torque_tv_per_s: list[float]
    """[N m/s]"""
    rms_estimation_error: list[float]
    """[rad/s^2]"""
    switch_rate: list[float]
    """Sign changes of s per second [1/s]."""


def metric(record: Metrics | RunMetrics | LiveMetrics, name: str) -> list[float]:
    """One metric of a record by its name (a table's row), [] if the record has none."""
    value = dict(record).get(name, [])
    return value if isinstance(value, list) else []


def rms(x: np.ndarray) -> np.ndarray:
    """Root mean square of each column: sqrt(mean(x^2)), shape (n,)."""
    x = np.asarray(x, dtype=float)
    return np.sqrt(np.mean(x * x, axis=0))


def max_abs(x: np.ndarray) -> np.ndarray:
    """Largest magnitude of each column, shape (n,)."""
    return np.max(np.abs(np.asarray(x, dtype=float)), axis=0)


def total_variation_per_second(x: np.ndarray, t: np.ndarray) -> np.ndarray:
    """sum_k |x_{k+1} - x_k| / (t_last - t_first) for each column: the chattering measure [unit/s]."""
    x = np.asarray(x, dtype=float)
    t = np.asarray(t, dtype=float)
    span = float(t[-1] - t[0]) if len(t) > 1 else 0.0
    if span <= 0.0:
        return np.zeros(x.shape[1] if x.ndim > 1 else 1)
    return np.sum(np.abs(np.diff(x, axis=0)), axis=0) / span


def steady_state(t: np.ndarray, t_from: float = STEADY_STATE_FROM) -> np.ndarray:
    """Boolean mask of the samples with t >= t_from."""
    return np.asarray(t) >= t_from


def summarize(
    t: np.ndarray,
    q: np.ndarray,
    q_des: np.ndarray,
    tau: np.ndarray,
    ee: np.ndarray,
    ee_des: np.ndarray,
    delta: np.ndarray | None = None,
    delta_hat: np.ndarray | None = None,
    *,
    t_from: float = STEADY_STATE_FROM,
) -> Metrics:
    """The steady-state metrics of one run (metrics.json's per-controller entry, without timing).

    rms_error_joint and max_error_joint [rad], rms_error_cartesian [m], torque_tv_per_s [N m/s], and
    rms_estimation_error [rad/s^2] when delta and delta_hat are given.
    """
    m = steady_state(t, t_from)
    if not m.any():
        raise ConfigError(f"the run has no samples at t >= {t_from} s, where steady-state metrics start")
    e = (q - q_des)[m]
    out: Metrics = {
        "rms_error_joint": rms(e).tolist(),
        "max_error_joint": max_abs(e).tolist(),
        "rms_error_cartesian": rms((ee - ee_des)[m]).tolist(),
        "torque_tv_per_s": total_variation_per_second(tau[m], t[m]).tolist(),
    }
    if delta is not None and delta_hat is not None:
        out["rms_estimation_error"] = rms((delta - delta_hat)[m]).tolist()
    return out
