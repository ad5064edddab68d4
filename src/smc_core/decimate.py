"""Decimation that keeps the envelope, for plots that must show switching as the band it is.

Keeping every k-th sample of a signal that switches every control step (the SMC's torque flips
sign ~900 times a second) aliases it into a slow random square wave, and joining each bucket's
minimum and maximum into one polyline draws a zigzag at the bucket rate, which reads as a slow
oscillation just the same. `envelope` instead cuts the samples into buckets of `stride` control
steps, anchored to the step index (so that successive redraws of a growing log cut the same buckets
and the picture does not shimmer), and keeps per bucket one instant (its last) with three values:
the minimum and maximum over the bucket, to be drawn as a filled band between them, and the
bucket's mean, to be drawn as the line on top (for a switching torque, its mean over a bucket is
the equivalent control that the switching averages to; the last sample of each bucket would jump
between the extremes and draw the zigzag again). Where the signal is smooth the band is as
thin as the line; where it switches, the band fills the range it switches over. With a stride of
one every sample is its own bucket (lo == hi == mean).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Envelope(NamedTuple):
    """One point per bucket: its last instant, and per column the bucket's min, max and mean."""

    t: np.ndarray
    """(m,) strictly ascending [s]: the bucket's last instant (a plot's x axis shared by every column)."""
    lo: np.ndarray
    """(m, k) each column's minimum over the bucket."""
    hi: np.ndarray
    """(m, k) each column's maximum over the bucket."""
    mean: np.ndarray
    """(m, k) each column's mean over the bucket (the line drawn on the band)."""

    def take(self, columns: slice) -> Envelope:
        """The same buckets, for some columns only."""
        return Envelope(self.t, self.lo[:, columns], self.hi[:, columns], self.mean[:, columns])


class Fragments(NamedTuple):
    """Per bucket met in one stretch of samples: its id, last instant, min, max, sum and count.

    A bucket cut by the stretch's ends appears in two stretches; `merge` joins them. Fragments of a
    stretch that no longer changes (a packed block of the log) can be kept and reused.
    """

    bucket: np.ndarray
    t_last: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    total: np.ndarray
    samples: np.ndarray


def fragments(step: np.ndarray, t: np.ndarray, Y: np.ndarray, stride: int) -> Fragments:
    """The buckets (bucket = step // stride) of one stretch of ascending steps, with their extremes."""
    step = np.asarray(step)
    t = np.asarray(t, dtype=float)
    Y = np.asarray(Y, dtype=float)
    if len(t) == 0:
        empty = np.empty((0, Y.shape[1] if Y.ndim == 2 else 0))
        return Fragments(np.empty(0, np.int64), np.empty(0), empty, empty, empty, np.empty(0))
    bucket = step // max(1, stride)
    starts = np.flatnonzero(np.r_[True, bucket[1:] != bucket[:-1]])
    ends = np.r_[starts[1:], len(t)] - 1
    return Fragments(
        bucket[starts],
        t[ends],
        np.minimum.reduceat(Y, starts, axis=0),
        np.maximum.reduceat(Y, starts, axis=0),
        np.add.reduceat(Y, starts, axis=0),
        (ends - starts + 1).astype(float),
    )


def merge(parts: list[Fragments]) -> Envelope:
    """Join the fragments of consecutive stretches into the envelope (see `envelope`)."""
    f = Fragments(*(np.concatenate(x) for x in zip(*parts)))
    if len(f.bucket) == 0:
        return Envelope(f.t_last, f.lo, f.hi, f.total)
    starts = np.flatnonzero(np.r_[True, f.bucket[1:] != f.bucket[:-1]])
    ends = np.r_[starts[1:], len(f.bucket)] - 1
    return Envelope(
        f.t_last[ends],
        np.minimum.reduceat(f.lo, starts, axis=0),
        np.maximum.reduceat(f.hi, starts, axis=0),
        np.add.reduceat(f.total, starts, axis=0) / np.add.reduceat(f.samples, starts)[:, None],
    )


def envelope(step: np.ndarray, t: np.ndarray, Y: np.ndarray, stride: int) -> Envelope:
    """Min/max decimation of `Y` (N, k) sampled at integer control steps `step` (N,, ascending).

    Per bucket of `stride` steps (bucket = step // stride): the bucket's last instant, each column's
    minimum and maximum over the bucket, and its mean. A stride of one keeps every sample.
    """
    t = np.asarray(t, dtype=float)
    Y = np.asarray(Y, dtype=float)
    if stride <= 1:
        return Envelope(t, Y, Y, Y)
    return merge([fragments(step, t, Y, stride)])


def bucket_stride(count: int, buckets: int) -> int:
    """The stride that cuts `count` steps into at most `buckets` buckets: 1 while they fit, else the
    smallest power of two that does. A power of two, so that a window that grows from the run's
    first step to its full length changes its stride only a few times (each change recuts every
    bucket) and the first second is drawn at the resolution its own length allows."""
    if count <= buckets:
        return 1
    return 1 << int(np.ceil(np.log2(count / buckets)))
