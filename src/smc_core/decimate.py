"""Decimation that keeps the envelope, for plots that must show switching as the band it is.

Keeping every k-th sample of a signal that switches every control step (the SMC's torque flips
sign ~800 times a second) aliases it into a slow random square wave. `envelope` instead cuts the
samples into buckets of `stride` control steps, anchored to the step index (so that successive
redraws of a growing log cut the same buckets and the picture does not shimmer), and keeps each
bucket's minimum and maximum, at the bucket's first and last instants, in the order the signal
goes (the maximum first where it falls across the bucket, so that a falling curve is not drawn as
a staircase of rising steps). A plot of the result draws the band the signal fills; where the
signal is smooth, it is the signal. With few samples (at most two per bucket) every sample is kept.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Fragments(NamedTuple):
    """Per bucket met in one stretch of samples: its id, first and last instant, min and max, and
    the first and last values.

    A bucket cut by the stretch's ends appears in two stretches; `merge` joins them. Fragments of a
    stretch that no longer changes (a packed block of the log) can be kept and reused.
    """

    bucket: np.ndarray
    t_first: np.ndarray
    t_last: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    y_first: np.ndarray
    y_last: np.ndarray


def fragments(step: np.ndarray, t: np.ndarray, Y: np.ndarray, stride: int) -> Fragments:
    """The buckets (bucket = step // stride) of one stretch of ascending steps, with their extremes."""
    step = np.asarray(step)
    t = np.asarray(t, dtype=float)
    Y = np.asarray(Y, dtype=float)
    if len(t) == 0:
        empty = np.empty((0, Y.shape[1] if Y.ndim == 2 else 0))
        return Fragments(np.empty(0, np.int64), np.empty(0), np.empty(0), empty, empty, empty, empty)
    bucket = step // stride
    starts = np.flatnonzero(np.r_[True, bucket[1:] != bucket[:-1]])
    ends = np.r_[starts[1:], len(t)] - 1
    return Fragments(
        bucket[starts],
        t[starts],
        t[ends],
        np.minimum.reduceat(Y, starts, axis=0),
        np.maximum.reduceat(Y, starts, axis=0),
        Y[starts],
        Y[ends],
    )


def merge(parts: list[Fragments]) -> tuple[np.ndarray, np.ndarray]:
    """Join the fragments of consecutive stretches into the envelope (see `envelope`)."""
    f = Fragments(*(np.concatenate(x) for x in zip(*parts)))
    if len(f.bucket) == 0:
        return f.t_first, f.lo
    starts = np.flatnonzero(np.r_[True, f.bucket[1:] != f.bucket[:-1]])
    ends = np.r_[starts[1:], len(f.bucket)] - 1
    t0, t1 = f.t_first[starts], f.t_last[ends]
    lo = np.minimum.reduceat(f.lo, starts, axis=0)
    hi = np.maximum.reduceat(f.hi, starts, axis=0)
    falling = f.y_first[starts] > f.y_last[ends]  # per bucket and column: the maximum comes first
    lo, hi = np.where(falling, hi, lo), np.where(falling, lo, hi)  # (first point, second point)
    pair = t1 > t0  # buckets with two or more samples give two points
    count = len(starts) + int(pair.sum())
    t_out = np.empty(count)
    Y_out = np.empty((count, lo.shape[1]))
    first = np.arange(len(starts)) + np.r_[0, np.cumsum(pair)[:-1]]  # where each bucket's points go
    t_out[first] = t0
    Y_out[first] = lo  # a bucket of one sample: lo == hi == the sample
    t_out[first[pair] + 1] = t1[pair]
    Y_out[first[pair] + 1] = hi[pair]
    return t_out, Y_out


def envelope(step: np.ndarray, t: np.ndarray, Y: np.ndarray, stride: int) -> tuple[np.ndarray, np.ndarray]:
    """Min/max decimation of `Y` (N, k) sampled at integer control steps `step` (N,, ascending).

    Returns (t_out, Y_out): per bucket of `stride` steps (bucket = step // stride), two points at
    the bucket's first and last instants holding each column's minimum and maximum (the maximum
    first where the column ends the bucket lower than it began); a bucket of one sample gives that
    sample. t_out is strictly ascending, so that it can be a
    plot's x axis shared by every column.
    """
    t = np.asarray(t, dtype=float)
    Y = np.asarray(Y, dtype=float)
    if stride <= 1 or len(t) < 3:
        return t, Y
    return merge([fragments(step, t, Y, stride)])
