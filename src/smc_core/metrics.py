"""Pure metric functions over logged arrays, and the per-run summary that `smc-sim run` writes.

Arrays are (N, n): one row per control step, one column per joint or Cartesian axis.
"""

from __future__ import annotations

from typing import NamedTuple, TypedDict

import numpy as np

from .errors import ConfigError

STEADY_STATE_FROM = 2.0
"""Steady-state metrics use t >= this [s] (docs/letter.md §4)."""
REACH_THRESHOLD = 0.03
"""|s| below which a joint counts as on the sliding surface [rad/s]: above the conventional SMC's
discrete chattering band at dt = 1 ms (|s| up to (delta + rho) dt, 0.015-0.023 rad/s measured) and
3 % of the letter's initial |s| (about 1 rad/s)."""


class MetricInfo(NamedTuple):
    """How a metric is named and shown everywhere (the CLI's table, metrics.md, the sweep's axes,
    the landscape's menu, the dashboard's live metrics)."""

    name: str
    """Its key in metrics.json and its column stem in sweep.csv."""
    label: str
    """In words: "RMS joint error"."""
    unit: str
    """Its unit: "rad"."""

    @property
    def title(self) -> str:
        """Its words and unit: "RMS joint error [rad]"."""
        return f"{self.label} [{self.unit}]"


METRICS: dict[str, MetricInfo] = {
    m.name: m
    for m in (
        MetricInfo("rms_error_joint", "RMS joint error", "rad"),
        MetricInfo("max_error_joint", "max joint error", "rad"),
        MetricInfo("rms_error_cartesian", "RMS path error x, y, z", "m"),
        MetricInfo("torque_tv_per_s", "torque variation", "N m/s"),
        MetricInfo("rms_estimation_error", "observer RMS δ − δ̂", "rad/s²"),
        MetricInfo("switch_rate", "switching, sign changes of s", "1/s"),
        MetricInfo("max_abs_s", "max |s|", "rad/s"),
        MetricInfo("reach_time", "reaching time", "s"),
        MetricInfo("chatter_amplitude", "chattering of s, RMS", "rad/s"),
        MetricInfo("chatter_frequency", "chattering of s, frequency", "Hz"),
        MetricInfo("torque_chatter_amplitude", "chattering of the applied τ, RMS", "N m"),
    )
}
"""Every metric's name, words and unit: the one table the faces read."""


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
    torque_chatter_amplitude: list[float]
    """RMS of the applied torque's fast part (`chatter`) [N m]."""


class SlidingMetrics(TypedDict, total=False):
    """How the run slides (`sliding_metrics`), one value per joint each."""

    reach_time: list[float | None]
    """The first t after which |s| stays below REACH_THRESHOLD to the end of the log [s]; 0 if it
    never left the band, None (null) if it is outside at the end."""
    max_abs_s: list[float]
    """Largest |s| in the steady state [rad/s]."""
    switch_rate: list[float]
    """Sign changes of s per second in the steady state [1/s]."""
    chatter_amplitude: list[float]
    """RMS of s's fast part in the steady state (`chatter`) [rad/s]."""
    chatter_frequency: list[float]
    """The dominant frequency of s's fast part in the steady state (`chatter`) [Hz]."""


class Divergence(TypedDict):
    """Where a run blew up: time [s], joint (1-based) and the value it reached."""

    t: float
    joint: int
    value: float | str


class RunMetrics(Metrics, SlidingMetrics, total=False):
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
    max_abs_s: list[float]
    """Largest |s| [rad/s]."""
    reach_time: list[float | None]
    """Reaching time of the current run (see SlidingMetrics) [s]."""
    chatter_amplitude: list[float]
    """[rad/s]"""
    chatter_frequency: list[float]
    """[Hz]"""
    torque_chatter_amplitude: list[float]
    """[N m]"""


def metric(record: Metrics | RunMetrics | LiveMetrics, name: str) -> list[float]:
    """One metric of a record by its name (a table's row), [] if the record has none; a value
    that is None (a joint not yet reaching) is nan."""
    value = dict(record).get(name, [])
    return [float("nan") if x is None else x for x in value] if isinstance(value, list) else []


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


CHATTER_FROM = 10.0
"""The chattering is what a signal holds above this frequency [Hz]: the letter's path and
disturbance vary below 1 Hz, the switching of a sampled sliding-mode law at tens to hundreds."""


def chatter(t: np.ndarray, x: np.ndarray, above: float = CHATTER_FROM) -> tuple[np.ndarray, np.ndarray]:
    """The chattering of each column of x (N, n), sampled evenly at t: (amplitude, frequency).

    The fast part of x is its content above `above` Hz: amplitude is its RMS [x's unit] (from the
    power spectrum of x less its mean under a Hann window, by Parseval), frequency the frequency of
    its largest spectral peak [Hz]. A sign flipping every control step is at the
    Nyquist frequency 1 / (2 dt); an actuator lag or a delay shows as a lower frequency. Zeros
    when the samples cannot hold that frequency (fewer than two periods of it)."""
    x = np.asarray(x, dtype=float)
    t = np.asarray(t, dtype=float)
    n = x.shape[1] if x.ndim > 1 else 1
    x = x.reshape(len(x), n)
    count = len(x)
    dt = float(t[1] - t[0]) if count > 1 else 0.0
    if dt <= 0 or count * dt * above < 2 or above >= 0.5 / dt:
        return np.zeros(n), np.zeros(n)
    window = np.hanning(count)[:, None]  # (keeps the slow part's leakage out of the fast band)
    power = np.abs(np.fft.rfft((x - x.mean(axis=0)) * window, axis=0)) ** 2 / np.mean(window**2)
    freqs = np.fft.rfftfreq(count, dt)
    fast = freqs >= above
    weight = np.where(freqs[fast] < 0.5 / dt, 2.0, 1.0)  # (rfft holds each frequency but Nyquist once)
    amplitude = np.sqrt(weight @ power[fast] / count**2)
    return amplitude, freqs[fast][np.argmax(power[fast], axis=0)]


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
    tau_applied: np.ndarray | None = None,
) -> Metrics:
    """The steady-state metrics of one run (metrics.json's per-controller entry, without timing).

    rms_error_joint and max_error_joint [rad], rms_error_cartesian [m], torque_tv_per_s [N m/s] of
    the commanded tau, torque_chatter_amplitude [N m] of the applied torque (`tau_applied`, or tau
    where the two are one), and rms_estimation_error [rad/s^2] when delta and delta_hat are given.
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
        "torque_chatter_amplitude": chatter(t[m], (tau if tau_applied is None else tau_applied)[m])[
            0
        ].tolist(),
    }
    if delta is not None and delta_hat is not None:
        out["rms_estimation_error"] = rms((delta - delta_hat)[m]).tolist()
    return out


def switch_rate(s: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Sign changes of each column of s (N, n) per second over the span of t [1/s].

    A zero between two signs counts as one change; a run that sits at exactly zero counts none.
    """
    s = np.asarray(s, dtype=float)
    t = np.asarray(t, dtype=float)
    span = float(t[-1] - t[0]) if len(t) > 1 else 0.0
    if span <= 0.0:
        return np.zeros(s.shape[1] if s.ndim > 1 else 1)
    signs = np.sign(s)
    out = np.empty(signs.shape[1])
    for j in range(signs.shape[1]):
        nonzero = signs[:, j][signs[:, j] != 0]
        out[j] = np.count_nonzero(nonzero[1:] != nonzero[:-1]) / span
    return out


def reach_time(t: np.ndarray, s: np.ndarray, threshold: float = REACH_THRESHOLD) -> list[float | None]:
    """Per joint, the first t after which |s| stays below `threshold` to the end of the samples:
    the time of the sample after the last one at or above it; t[0] if none is; None if the last
    sample is (the joint is not on the surface at the end) [s]."""
    t = np.asarray(t, dtype=float)
    outside = np.abs(np.asarray(s, dtype=float)) >= threshold
    out: list[float | None] = []
    for j in range(outside.shape[1]):
        idx = np.flatnonzero(outside[:, j])
        if len(idx) == 0:
            out.append(float(t[0]) if len(t) else 0.0)
        elif idx[-1] == len(t) - 1:
            out.append(None)
        else:
            out.append(float(t[idx[-1] + 1]))
    return out


def sliding_metrics(
    t: np.ndarray, s: np.ndarray, *, t_from: float = STEADY_STATE_FROM, threshold: float = REACH_THRESHOLD
) -> SlidingMetrics:
    """reach_time over the whole log, and max_abs_s, switch_rate and the chattering of s
    (chatter_amplitude, chatter_frequency) over t >= t_from (empty lists when no sample is that late)."""
    m = steady_state(t, t_from)
    if not m.any():
        return {"reach_time": reach_time(t, s, threshold), "max_abs_s": [], "switch_rate": []}
    s_m, t_m = np.asarray(s)[m], np.asarray(t)[m]
    amplitude, frequency = chatter(t_m, s_m)
    return {
        "reach_time": reach_time(t, s, threshold),
        "max_abs_s": max_abs(s_m).tolist(),
        "switch_rate": switch_rate(s_m, t_m).tolist(),
        "chatter_amplitude": amplitude.tolist(),
        "chatter_frequency": frequency.tolist(),
    }
