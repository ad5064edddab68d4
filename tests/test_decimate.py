"""Envelope decimation keeps every bucket's extremes and mean, anchored to the step index; switch_rate
counts."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from smc_core.decimate import bucket_stride, envelope
from smc_core.metrics import switch_rate


def test_a_switching_signal_is_one_band_per_bucket_where_striding_aliases_it():
    """+-1 every step (the SMC's chattering): every bucket's band spans -1 to +1 and its mean is the
    average (0), so neither edge nor line zigzags at the bucket rate; striding shows one level."""
    k = np.arange(5000)
    y = np.where(k % 2 == 0, 1.0, -1.0)[:, None] * 19.0
    env = envelope(k, k * 1e-3, y, stride=34)
    assert np.all(np.diff(env.t) > 0) and len(env.t) == -(-5000 // 34)
    assert np.all(env.lo[:, 0] == -19.0) and np.all(env.hi[:, 0] == 19.0)
    assert np.all(np.abs(env.mean[:-1, 0]) < 19.0 / 34 + 1e-12)  # even buckets: mean 0; odd: ±1/34
    assert len(np.unique(y[::34, 0])) == 1  # what the old stride showed: one level only


def test_a_smooth_curve_is_its_own_thin_band():
    """A ramp's band is one step wide and its mean is the ramp at the bucket's middle."""
    k = np.arange(1000)
    ramp = (k * 1e-3)[:, None]
    env = envelope(k, k * 1e-3, ramp, stride=25)
    assert np.allclose(env.hi - env.lo, 24e-3) and np.all(np.diff(env.mean[:, 0]) > 0)
    assert np.allclose(env.mean[:, 0], (env.lo[:, 0] + env.hi[:, 0]) / 2)


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(min_value=1, max_value=400),
    start=st.integers(min_value=0, max_value=10_000),
    stride=st.integers(min_value=1, max_value=40),
    seed=st.integers(min_value=0, max_value=2**31),
)
def test_each_bucket_holds_its_steps_extremes_and_mean_at_its_last_instant(n, start, stride, seed):
    """Per bucket of `stride` steps (anchored to the step index): t is its last instant, lo, hi and
    mean its samples' min, max and mean; lo <= mean <= hi."""
    k = np.arange(start, start + n)
    y = np.random.default_rng(seed).standard_normal((n, 2))
    env = envelope(k, k * 1e-3, y, stride)
    assert np.all(np.diff(env.t) > 0) and env.lo.shape == env.hi.shape == env.mean.shape == (len(env.t), 2)
    buckets = k // stride
    for i, b in enumerate(np.unique(buckets)):
        rows = buckets == b
        assert env.t[i] == k[rows][-1] * 1e-3
        assert env.lo[i].tolist() == y[rows].min(axis=0).tolist()
        assert env.hi[i].tolist() == y[rows].max(axis=0).tolist()
        assert np.allclose(env.mean[i], y[rows].mean(axis=0))
    assert np.all(env.lo <= env.mean + 1e-12) and np.all(env.mean <= env.hi + 1e-12)


def test_buckets_are_anchored_to_the_step_so_a_growing_window_redraws_the_same_points():
    """Two windows of one log that overlap give the same points for the buckets both hold whole."""
    k = np.arange(10_000)
    y = np.sin(k * 0.37)[:, None]
    a = envelope(k[1000:6000], k[1000:6000] * 1e-3, y[1000:6000], 50)
    b = envelope(k[1013:6013], k[1013:6013] * 1e-3, y[1013:6013], 50)
    common = (a.t >= 1.1) & (a.t < 5.95)
    theirs = np.isin(b.t, a.t[common])
    assert np.array_equal(a.t[common], b.t[theirs])
    for field in ("lo", "hi", "mean"):
        assert np.array_equal(getattr(a, field)[common], getattr(b, field)[theirs])


def test_the_stride_fits_the_rows_there_are_in_powers_of_two():
    """Up to `buckets` steps: every step; beyond, the smallest power of two that fits, so that the
    first second of a 5 s window is cut as finely as one second allows."""
    assert [bucket_stride(c, 150) for c in (1, 150, 151, 300, 301, 1000, 5000)] == [1, 1, 2, 2, 4, 8, 64]
    assert all(-(-c // bucket_stride(c, 150)) <= 150 for c in range(1, 30_000, 97))


def test_switch_rate_counts_sign_changes_per_second():
    """+-1 every step over 1 s at 1 ms: 999 changes in 0.999 s; a constant sign: none; zeros skipped."""
    t = np.arange(1000) * 1e-3
    s = np.column_stack(
        [np.where(np.arange(1000) % 2, 1.0, -1.0), np.ones(1000), np.r_[1.0, np.zeros(998), -1.0]]
    )
    rate = switch_rate(s, t)
    assert rate[0] == 999 / 0.999 and rate[1] == 0.0 and rate[2] == 1 / 0.999
