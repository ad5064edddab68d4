"""What the plots and the live metrics show of a run: its last seconds, decimated by envelope."""

from __future__ import annotations

import numpy as np

from ..decimate import Envelope, Fragments, bucket_stride, envelope, fragments, merge
from ..log import CHUNK, RunLog
from ..metrics import (
    REACH_THRESHOLD,
    LiveMetrics,
    chatter,
    max_abs,
    rms,
    switch_rate,
    total_variation_per_second,
)

SIGNALS = (
    "delta", "delta_hat", "tau", "error", "estimation_error", "abs_s", "tau_ext", "tau_applied",
    "velocity_error",
)  # fmt: skip
"""The signals of a plot window, in the order of `plot_columns`."""


class PlotWindows:
    """The plot window of each controller's log, in at most `points` buckets.

    Decimated by envelope (each bucket's min, max and last value, buckets anchored to the step
    index), so that switching at every step shows as the band it fills. The stride is the power of
    two that fits the rows the window holds (`decimate.bucket_stride`): a window of at most `points`
    steps, and so the first steps of every run, is every sample, and the first second of a 5 s window
    is drawn at the resolution of one second, not of five. The buckets of a log's packed blocks are
    computed once and kept (a 20 s window at 0.1 ms is 200 000 rows: only the open rows are reduced
    at each redraw); the window starts at a whole bucket. Used by the simulation thread only.
    """

    def __init__(self, points: int) -> None:
        self.points = points
        """How many buckets a window has at most."""
        self._cache: dict[str, tuple[RunLog, int, dict[int, Fragments]]] = {}
        """Per name: the log (the object itself: an id() can be reused by the next log), the stride,
        and the buckets of each of its packed blocks."""

        self._open: dict[str, tuple[RunLog, int, int, int, Fragments]] = {}
        """Per name: the log, the stride, the first open row, the row its whole buckets end at, and
        those buckets (the open rows before that row, reduced at an earlier pass)."""

    def forget(self, name: str) -> None:
        """Drop what is kept for `name` (a run that is no longer drawn)."""
        self._cache.pop(name, None)
        self._open.pop(name, None)

    def _open_fragments(self, name: str, log: RunLog, start: int, total: int, stride: int) -> list[Fragments]:
        """The buckets of the open rows start .. total - 1: those of the whole buckets an earlier pass
        reduced are kept (rows never change), so that a pass reduces only the rows appended since
        (200 at 1x and 5 Hz, where the open rows grow to 4096)."""
        kept = self._open.get(name)
        if kept is not None and kept[0] is log and kept[1:3] == (stride, start) and kept[3] <= total:
            done, first = [kept[4]], kept[3]
        else:
            done, first = [], start
        fresh = _fragments(log, log.rows(first, total), first, stride)
        whole = total // stride * stride  # (the rows before it fill whole buckets)
        if whole > first:
            k = int(np.searchsorted(fresh.bucket, whole // stride))
            head = Fragments(*(x[:k] for x in fresh))
            merged = Fragments(*(np.concatenate(x) for x in zip(done[0], head))) if done else head
            self._open[name] = (log, stride, start, whole, merged)
        return [*done, fresh]

    def window(
        self, name: str, log: RunLog, seconds: float, dt: float, end: int | None = None
    ) -> dict[str, np.ndarray]:
        """The `seconds` of `log` (controller `name`, control period `dt`) that end at row `end`
        (exclusive; None: the newest). Keys: t (each bucket's last instant), stride (0-d: control
        steps per bucket) and, per signal of SIGNALS (delta, delta_hat, tau, error = |q - q_des| and
        estimation_error = |delta - delta_hat|), its mean per bucket and `<signal>_lo`,
        `<signal>_hi`, the bucket's minimum and maximum (equal to it where the stride is 1); also
        abs_s = |s| (the sliding variable), tau_ext (a kick's or a push's torque) and tau_applied
        (what the plant receives: tau, but on the real arm)."""
        n = log.n
        blocks, total = log.packed()
        if end is not None:
            total = min(total, end)
        count = max(1, round(seconds / dt))
        stride = bucket_stride(min(count, max(total, 1)), self.points)
        if stride == 1:
            rows = _rows(log, count, end)
            env = envelope(np.arange(len(rows)), rows[:, 0], plot_columns(log, rows), 1)
        else:
            first_bucket = max(0, total - count) // stride
            owner, owner_stride, cache = self._cache.get(name, (None, 0, {}))
            if owner is not log or owner_stride != stride:  # a new log (reset, restart), another size
                cache = {}
                self._cache[name] = (log, stride, cache)
            parts = []
            for i, block in enumerate(blocks):
                start = i * CHUNK
                if start + CHUNK <= first_bucket * stride or start >= total:
                    continue  # wholly outside the window
                if start + CHUNK <= total:
                    if i not in cache:
                        cache[i] = _fragments(log, block, start, stride)
                    parts.append(cache[i])
                else:  # the block the window ends in (scrubbing back): not kept
                    parts.append(_fragments(log, block[: total - start], start, stride))
            start = len(blocks) * CHUNK
            if total > start:
                parts += self._open_fragments(name, log, start, total, stride)
            keep = [
                p._replace(**{f: getattr(p, f)[p.bucket >= first_bucket] for f in p._fields}) for p in parts
            ]
            empty = np.empty((0, len(SIGNALS) * n))
            env = merge(keep) if keep else Envelope(np.empty(0), empty, empty, empty)
        return _as_window(env, n, stride)


def detail_window(log: RunLog, t0: float, t1: float, dt: float, points: int) -> dict[str, np.ndarray]:
    """The rows of `log` from t0 to t1 [s] as a plot window (the keys of `PlotWindows.window`): every
    control step when there are at most `points`, else in buckets of the power of two that fits
    (a zoomed chart's detail: its bound is `points` rows)."""
    first = max(0, int(np.floor(t0 / dt + 1e-9)))
    end = max(first, min(len(log), int(np.ceil(t1 / dt - 1e-9)) + 1))
    rows = log.rows(first, end)
    stride = bucket_stride(max(len(rows), 1), points)
    env = envelope(np.arange(first, first + len(rows)), rows[:, 0], plot_columns(log, rows), stride)
    return _as_window(env, log.n, stride)


def _as_window(env: Envelope, n: int, stride: int) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {"t": env.t, "stride": np.array(stride)}
    for i, key in enumerate(SIGNALS):
        part = env.take(slice(i * n, (i + 1) * n))
        out[key], out[f"{key}_lo"], out[f"{key}_hi"] = part.mean, part.lo, part.hi
    return out


def aligned(t: np.ndarray, other: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """`other` (a window of another log) on the instants `t`: its value where it has that instant,
    nan elsewhere (windows of one dt and length share their bucket instants)."""
    t_other = other["t"]
    idx = np.minimum(np.searchsorted(t_other, t), max(len(t_other) - 1, 0))
    ok = (idx < len(t_other)) & (t_other[idx] == t) if len(t_other) else np.zeros(len(t), bool)
    out = {"t": t, "stride": other.get("stride", np.array(1))}
    for key, values in other.items():
        if values.ndim != 2:
            continue
        column = np.full((len(t), values.shape[1]), np.nan)
        column[ok] = values[idx[ok]]
        out[key] = column
    return out


def _rows(log: RunLog, count: int, end: int | None) -> np.ndarray:
    """The `count` rows of `log` that end at row `end` (exclusive; None: the newest)."""
    return log.tail_matrix(count) if end is None else log.rows(end - count, end)


def phase_trail(
    log: RunLog, v_des: np.ndarray, dt: float, seconds: float, points: int, end: int | None = None
) -> dict[str, np.ndarray]:
    """The phase-plane trail over the `seconds` that end at row `end` (None: the newest): every k-th
    row, so that at most `points` remain, ending with the last (each a real state of the run, not
    an envelope): t, e = q - q_des and e_dot = v - v_des, with `v_des` the reference's v (N, n)."""
    total = len(log) if end is None else min(end, len(log))
    index = np.arange(max(0, total - max(1, round(seconds / dt))), total)
    if len(index) > points:
        every = -(-len(index) // points)
        index = index[(len(index) - 1) % every :: every]
    rows = log.take(index)  # (only the rows drawn: a trail is 90 of 5000)
    c = log.columns
    steps = np.clip(np.rint(rows[:, 0] / dt).astype(int), 0, len(v_des) - 1)
    return {
        "t": rows[:, 0],
        "e": rows[:, c("q")] - rows[:, c("q_des")],
        "e_dot": rows[:, c("v")] - v_des[steps],
    }


def plot_columns(log: RunLog, rows: np.ndarray) -> np.ndarray:
    """delta, delta_hat, tau, |q - q_des|, |delta - delta_hat|, |s|, tau_ext, the applied torque
    (tau itself but on the real arm) and |dq_meas - v|, the measured velocity's error (0 but on the
    real arm), of log rows, side by side (N, 9n), in the order of SIGNALS.

    The distances are taken before decimation, so that each bucket keeps their true extremes.
    """
    c = log.columns
    delta, delta_hat = rows[:, c("delta")], rows[:, c("delta_hat")]
    return np.hstack(
        [
            delta,
            delta_hat,
            rows[:, c("tau")],
            np.abs(rows[:, c("q")] - rows[:, c("q_des")]),
            np.abs(delta - delta_hat),
            np.abs(rows[:, c("s")]),
            rows[:, c("tau_ext")],
            rows[:, c("tau_applied" if log.real else "tau")],
            np.abs(rows[:, c("dq_meas")] - rows[:, c("v")]) if log.real else np.zeros_like(delta),
        ]
    )


def _fragments(log: RunLog, rows: np.ndarray, first_row: int, stride: int) -> Fragments:
    """Bucket extremes of `rows`, the log's rows from `first_row` on (row k is step k)."""
    steps = np.arange(first_row, first_row + len(rows))
    return fragments(steps, rows[:, 0], plot_columns(log, rows), stride)


def window_metrics(log: RunLog, seconds: float, dt: float, end: int | None = None) -> LiveMetrics:
    """The live metrics over the `seconds` of `log` that end at row `end` (None: the newest; at most
    20 000 steps): rms_error_joint [rad], torque_tv_per_s [N m/s], rms_estimation_error [rad/s^2],
    switch_rate [1/s] and max_abs_s [rad/s]."""
    rows = _rows(log, min(round(seconds / dt), 20_000), end)
    if len(rows) < 2:
        return {}
    c = log.columns
    t, s = rows[:, 0], rows[:, c("s")]
    amplitude, frequency = chatter(t, s)
    applied = rows[:, c("tau_applied")] if log.real else rows[:, c("tau")]
    return {
        "chatter_amplitude": amplitude.tolist(),
        "chatter_frequency": frequency.tolist(),
        "torque_chatter_amplitude": chatter(t, applied)[0].tolist(),
        "rms_error_joint": rms(rows[:, c("q")] - rows[:, c("q_des")]).tolist(),
        "torque_tv_per_s": total_variation_per_second(rows[:, c("tau")], t).tolist(),
        "rms_estimation_error": rms(rows[:, c("delta")] - rows[:, c("delta_hat")]).tolist(),
        "switch_rate": switch_rate(s, t).tolist(),
        "max_abs_s": max_abs(s).tolist(),
    }


class ReachTracker:
    """The reaching time (`metrics.reach_time`) of logs: each packed block's part is computed once,
    so that a growing log or a scrub back through a long one reads only its open rows."""

    def __init__(self, threshold: float = REACH_THRESHOLD) -> None:
        self.threshold = threshold
        self._cache: dict[str, tuple[RunLog, dict[int, np.ndarray]]] = {}
        """Per controller: the log (the object itself) and, per packed block, the index of its last
        row outside the band per joint (-1 if none)."""

    def _last(self, s: np.ndarray, first_row: int) -> np.ndarray:
        outside = np.abs(s) >= self.threshold
        any_row = outside.any(axis=0)
        last = len(s) - 1 - np.argmax(outside[::-1], axis=0)
        return np.where(any_row, first_row + last, -1)

    def reach_time(self, name: str, log: RunLog, dt: float, end: int | None = None) -> list[float | None]:
        """Per joint [s], as `metrics.reach_time` of the rows before `end` (None: all)."""
        blocks, open_rows = log.pieces()
        total = len(blocks) * CHUNK + len(open_rows)
        end = total if end is None else min(end, total)
        if end <= 0:
            return []
        owner, cache = self._cache.get(name, (None, {}))
        if owner is not log:
            cache = {}
            self._cache[name] = (log, cache)
        sc = log.columns("s")
        last = np.full(log.n, -1)
        for i, block in enumerate(blocks):
            start = i * CHUNK
            if start >= end:
                break
            if start + CHUNK <= end:
                if i not in cache:
                    cache[i] = self._last(block[:, sc], start)
                last = np.maximum(last, cache[i])
            else:
                last = np.maximum(last, self._last(block[: end - start, sc], start))
        start = len(blocks) * CHUNK
        if end > start:
            last = np.maximum(last, self._last(open_rows[: end - start, sc], start))
        return [None if k == end - 1 else (k + 1) * dt for k in last.tolist()]
