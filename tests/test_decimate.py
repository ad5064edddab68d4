"""Envelope decimation keeps every bucket's extremes, anchored to the step index; switch_rate counts."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from smc_core.decimate import envelope
from smc_core.metrics import switch_rate


def test_a_switching_signal_keeps_its_band_where_striding_aliases_it():
    """+-1 every step (the SMC's chattering): every bucket shows both -1 and +1; striding shows one."""
    k = np.arange(5000)
    y = np.where(k % 2 == 0, 1.0, -1.0)[:, None] * 19.0
    t_out, y_out = envelope(k, k * 1e-3, y, stride=34)
    assert y_out.min() == -19.0 and y_out.max() == 19.0
    assert np.all(np.diff(t_out) > 0)
    pairs = np.sort(y_out[:, 0].reshape(-1, 2), axis=1)  # each bucket's two points
    assert np.all(pairs[:, 0] == -19.0) and np.all(pairs[:, 1] == 19.0)
    assert len(np.unique(y[::34, 0])) == 1  # what the old stride showed: one level only


def test_a_falling_curve_stays_falling():
    """Each bucket's extremes go in the signal's order: a falling ramp decimates to a falling line
    (min-then-max in every bucket drew it as a staircase of rising steps), a rising one to a rising."""
    k = np.arange(1000)
    ramp = np.c_[1.0 - k * 1e-3, k * 1e-3]  # one column falls, the other rises
    _, y_out = envelope(k, k * 1e-3, ramp, stride=25)
    assert np.all(np.diff(y_out[:, 0]) < 0) and np.all(np.diff(y_out[:, 1]) > 0)


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(min_value=3, max_value=400),
    start=st.integers(min_value=0, max_value=10_000),
    stride=st.integers(min_value=1, max_value=40),
    seed=st.integers(min_value=0, max_value=2**31),
)
def test_the_envelope_holds_each_buckets_extremes_and_nothing_else(n, start, stride, seed):
    """Per bucket of `stride` steps: its min and max appear, every output value is a sample's value."""
    k = np.arange(start, start + n)
    y = np.random.default_rng(seed).standard_normal((n, 2))
    t_out, y_out = envelope(k, k * 1e-3, y, stride)
    assert np.all(np.diff(t_out) > 0) and y_out.shape[1] == 2
    assert y_out.min(axis=0).tolist() == y.min(axis=0).tolist()
    assert y_out.max(axis=0).tolist() == y.max(axis=0).tolist()
    assert np.isin(y_out, y).all()
    if stride > 1:
        assert len(t_out) <= 2 * (n // stride + 2)


def test_buckets_are_anchored_to_the_step_so_a_growing_window_redraws_the_same_points():
    """Two windows of one log that overlap give the same points for the buckets both hold whole."""
    k = np.arange(10_000)
    y = np.sin(k * 0.37)[:, None]
    a_t, a_y = envelope(k[1000:6000], k[1000:6000] * 1e-3, y[1000:6000], 50)
    b_t, b_y = envelope(k[1013:6013], k[1013:6013] * 1e-3, y[1013:6013], 50)
    common = (a_t >= 1.05) & (a_t < 5.95)
    assert np.array_equal(a_t[common], b_t[np.isin(b_t, a_t[common])])
    assert np.array_equal(a_y[common], b_y[np.isin(b_t, a_t[common])])


def test_switch_rate_counts_sign_changes_per_second():
    """+-1 every step over 1 s at 1 ms: 999 changes in 0.999 s; a constant sign: none; zeros skipped."""
    t = np.arange(1000) * 1e-3
    s = np.column_stack(
        [np.where(np.arange(1000) % 2, 1.0, -1.0), np.ones(1000), np.r_[1.0, np.zeros(998), -1.0]]
    )
    rate = switch_rate(s, t)
    assert rate[0] == 999 / 0.999 and rate[1] == 0.0 and rate[2] == 1 / 0.999
