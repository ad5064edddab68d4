"""Decimation that keeps the envelope, for plots that must show switching as the band it is.

Keeping every k-th sample of a signal that switches every control step (the SMC's torque flips
sign ~800 times a second) aliases it into a slow random square wave. `envelope` instead cuts the
samples into buckets of `stride` control steps, anchored to the step index (so that successive
redraws of a growing log cut the same buckets and the picture does not shimmer), and keeps each
bucket's minimum and maximum, at the bucket's first and last instants. A plot of the result draws
the band the signal fills; where the signal is smooth, min and max coincide and the line is the
signal. With few samples (at most two per bucket) every sample is kept.
"""

from __future__ import annotations

import numpy as np


def envelope(step: np.ndarray, t: np.ndarray, Y: np.ndarray, stride: int) -> tuple[np.ndarray, np.ndarray]:
    """Min/max decimation of `Y` (N, k) sampled at integer control steps `step` (N,, ascending).

    Returns (t_out, Y_out): per bucket of `stride` steps (bucket = step // stride), the bucket's
    first instant with each column's minimum and its last instant with each column's maximum; a
    bucket of one sample gives that sample. t_out is strictly ascending, so that it can be a
    plot's x axis shared by every column.
    """
    step = np.asarray(step)
    t = np.asarray(t, dtype=float)
    Y = np.asarray(Y, dtype=float)
    if stride <= 1 or len(t) < 3:
        return t, Y
    bucket = step // stride
    starts = np.flatnonzero(np.r_[True, bucket[1:] != bucket[:-1]])
    ends = np.r_[starts[1:], len(t)] - 1  # last index of each bucket
    lo = np.minimum.reduceat(Y, starts, axis=0)
    hi = np.maximum.reduceat(Y, starts, axis=0)
    pair = ends > starts  # buckets with two or more samples give two points
    count = len(starts) + int(pair.sum())
    t_out = np.empty(count)
    Y_out = np.empty((count, Y.shape[1]))
    first = np.arange(len(starts)) + np.r_[0, np.cumsum(pair)[:-1]]  # where each bucket's points go
    t_out[first] = t[starts]
    Y_out[first] = np.where(pair[:, None], lo, Y[starts])
    t_out[first[pair] + 1] = t[ends[pair]]
    Y_out[first[pair] + 1] = hi[pair]
    return t_out, Y_out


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
