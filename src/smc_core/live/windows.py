"""What the plots and the live metrics show of a run: its last seconds, decimated by envelope."""

from __future__ import annotations

import numpy as np

from ..decimate import Fragments, fragments, merge
from ..log import CHUNK, RunLog
from ..metrics import LiveMetrics, rms, switch_rate, total_variation_per_second


class PlotWindows:
    """The plot window of each controller's log, in at most about `points` rows.

    Decimated by envelope (each bucket's min and max, buckets anchored to the step index), so that
    switching at every step shows as the band it fills; a window of at most `points` steps is every
    sample. The buckets of a log's packed blocks are computed once and kept (a 20 s window at 0.1 ms
    is 200 000 rows: only the open rows are reduced at each redraw); the window starts at a whole
    bucket. Used by the simulation thread only.
    """

    def __init__(self, points: int) -> None:
        self.points = points
        """About how many rows a window has at most."""
        self._cache: dict[str, tuple[tuple, dict[int, Fragments]]] = {}
        """Per controller: (log id, stride) and the buckets of each packed block."""

    def window(self, name: str, log: RunLog, seconds: float, dt: float) -> dict[str, np.ndarray]:
        """The last `seconds` of `log` (controller `name`, control period `dt`): t, delta, delta_hat,
        tau, error (|q - q_des|) and estimation_error (|delta - delta_hat|)."""
        n = log.n
        count = max(1, round(seconds / dt))
        stride = 1 if count <= self.points else -(-count // (self.points // 2))
        if stride == 1:
            rows = log.tail_matrix(count)
            t, columns = rows[:, 0], plot_columns(log, rows)
        else:
            blocks, open_rows = log.pieces()
            total = len(blocks) * CHUNK + len(open_rows)
            first_bucket = max(0, total - count) // stride
            key = (id(log), stride)
            owner, cache = self._cache.get(name, (None, {}))
            if owner != key:  # a new log (reset, restart) or another bucket size
                cache = {}
                self._cache[name] = (key, cache)
            parts = []
            for i, block in enumerate(blocks):
                if (i + 1) * CHUNK <= first_bucket * stride:
                    continue  # wholly before the window
                if i not in cache:
                    cache[i] = _fragments(log, block, i * CHUNK, stride)
                parts.append(cache[i])
            parts.append(_fragments(log, open_rows, len(blocks) * CHUNK, stride))
            keep = [
                p._replace(**{f: getattr(p, f)[p.bucket >= first_bucket] for f in p._fields}) for p in parts
            ]
            t, columns = merge(keep)
        return {
            "t": t,
            "delta": columns[:, :n],
            "delta_hat": columns[:, n : 2 * n],
            "tau": columns[:, 2 * n : 3 * n],
            "error": columns[:, 3 * n : 4 * n],
            "estimation_error": columns[:, 4 * n :],
        }


def plot_columns(log: RunLog, rows: np.ndarray) -> np.ndarray:
    """delta, delta_hat, tau, |q - q_des| and |delta - delta_hat| of log rows, side by side (N, 5n).

    The two distances are taken before decimation, so that each bucket keeps their true extremes.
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
        ]
    )


def _fragments(log: RunLog, rows: np.ndarray, first_row: int, stride: int) -> Fragments:
    """Bucket extremes of `rows`, the log's rows from `first_row` on (row k is step k)."""
    steps = np.arange(first_row, first_row + len(rows))
    return fragments(steps, rows[:, 0], plot_columns(log, rows), stride)


def window_metrics(log: RunLog, seconds: float, dt: float) -> LiveMetrics:
    """The live metrics over the last `seconds` of `log` (at most 20 000 steps): rms_error_joint
    [rad], torque_tv_per_s [N m/s], rms_estimation_error [rad/s^2], switch_rate [1/s]."""
    count = min(round(seconds / dt), 20_000)
    w = log.tail(count, blocks=("q", "q_des", "tau", "delta", "delta_hat", "s"))
    if len(w["t"]) < 2:
        return {}
    return {
        "rms_error_joint": rms(w["q"] - w["q_des"]).tolist(),
        "torque_tv_per_s": total_variation_per_second(w["tau"], w["t"]).tolist(),
        "rms_estimation_error": rms(w["delta"] - w["delta_hat"]).tolist(),
        "switch_rate": switch_rate(w["s"], w["t"]).tolist(),
    }
