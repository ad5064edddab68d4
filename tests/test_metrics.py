"""Metric functions on small cases worked by hand."""

from __future__ import annotations

import numpy as np
import pytest

from smc_core import ConfigError
from smc_core.metrics import max_abs, rms, steady_state, summarize, total_variation_per_second


def test_rms_and_max_abs_per_column():
    """rms([3, -4]) = sqrt(12.5); max_abs takes magnitudes; both act per column."""
    x = np.array([[3.0, 1.0], [-4.0, 1.0]])
    assert rms(x) == pytest.approx([np.sqrt(12.5), 1.0])
    assert max_abs(x) == pytest.approx([4.0, 1.0])


def test_total_variation_per_second():
    """x = 0, 1, -1, 0 over 3 s: |1| + |-2| + |1| = 4, so 4/3 per second."""
    t = np.array([0.0, 1.0, 2.0, 3.0])
    x = np.array([[0.0], [1.0], [-1.0], [0.0]])
    assert total_variation_per_second(x, t) == pytest.approx([4.0 / 3.0])


def test_summarize_uses_the_steady_state_window_only():
    """Errors before t = 2 s do not count: a huge transient at t = 0 leaves the metrics untouched."""
    t = np.array([0.0, 1.0, 2.0, 3.0])
    q_des = np.zeros((4, 1))
    q = np.array([[100.0], [100.0], [0.1], [-0.1]])
    tau = np.array([[50.0], [-50.0], [1.0], [2.0]])
    ee = np.zeros((4, 3))
    m = summarize(t, q, q_des, tau, ee, ee, q, q_des)
    assert m["rms_error_joint"] == pytest.approx([0.1])
    assert m["max_error_joint"] == pytest.approx([0.1])
    assert m["torque_tv_per_s"] == pytest.approx([1.0])
    assert m["rms_estimation_error"] == pytest.approx([0.1])
    assert steady_state(t).tolist() == [False, False, True, True]


def test_summarize_refuses_a_run_shorter_than_the_window():
    """A run that ends before t = 2 s has no steady state to measure: ConfigError."""
    t = np.array([0.0, 1.0])
    z = np.zeros((2, 1))
    with pytest.raises(ConfigError, match=r"no samples at t >= 2\.0 s"):
        summarize(t, z, z, z, np.zeros((2, 3)), np.zeros((2, 3)))


def test_reach_time_is_when_s_enters_the_band_for_good():
    """Joint 1 enters at 0.3 s and leaves again briefly at 0.5 s (its reaching time is after that
    last excursion), joint 2 never leaves, joint 3 is outside at the end."""
    from smc_core.metrics import reach_time

    t = np.arange(10) * 0.1
    s = np.full((10, 3), 0.001)
    s[:3, 0], s[5, 0] = 1.0, -0.05
    s[9, 2] = 0.2
    assert reach_time(t, s, threshold=0.03) == [pytest.approx(0.6), 0.0, None]


def test_the_letters_runs_reach_the_surface_and_slide_in_their_bands(model, default_reference):
    """At the defaults every joint of each law reaches |s| < 0.03 rad/s within 0.5 s and stays;
    the SMC's large switching gain reaches first and chatters in the widest band."""
    import dataclasses

    from smc_core import SimConfig, Simulation
    from smc_core.metrics import sliding_metrics

    runs = {}
    for name in ("smc", "usosmo", "sta"):
        cfg = dataclasses.replace(SimConfig(duration=4.0), controller=name)
        log = Simulation(cfg, model, default_reference).run()
        runs[name] = sliding_metrics(log.array("t"), log.array("s"))
    for name, m in runs.items():
        assert all(r is not None and 0.0 < r < 0.5 for r in m["reach_time"]), (name, m["reach_time"])
    assert max(runs["smc"]["reach_time"]) < min(runs["usosmo"]["reach_time"])
    assert min(runs["smc"]["max_abs_s"]) > 10 * max(runs["usosmo"]["max_abs_s"] + runs["sta"]["max_abs_s"])


def test_every_face_names_a_metric_from_the_one_table():
    """The CLI's table, metrics.md, the sweep's axes and the landscape's menu, and the live metrics
    panel take each metric's words and unit from `metrics.METRICS`: every metric a run reports
    has its entry, and a title there is what they print."""
    from smc_core.batch import METRIC_LABELS, METRIC_NAMES
    from smc_core.metrics import METRICS, Metrics, SlidingMetrics

    assert set(Metrics.__annotations__) | set(SlidingMetrics.__annotations__) == set(METRICS)
    assert {name: METRICS[name].title for name in METRIC_NAMES} == METRIC_LABELS
    assert len({m.title for m in METRICS.values()}) == len(METRICS)


def test_chatter_is_the_fast_part_s_rms_and_its_frequency():
    """A slow wave plus a fast one: the chattering is the fast one's RMS (a/√2) at its frequency;
    a sign flipping every step is at the Nyquist frequency 1 / (2 dt)."""
    from smc_core.metrics import chatter

    t = np.arange(0, 4.0, 1e-3)
    slow = 0.5 * np.sin(2 * np.pi * 0.5 * t)
    fast = 0.01 * np.sin(2 * np.pi * 120.0 * t)
    amplitude, frequency = chatter(t, np.column_stack([slow + fast, slow]))
    assert amplitude[0] == pytest.approx(0.01 / np.sqrt(2), rel=0.05) and frequency[0] == pytest.approx(
        120, abs=1
    )
    assert amplitude[1] < 1e-4  # (the slow wave alone hardly chatters)
    flips = 0.003 * (-1.0) ** np.arange(len(t))
    amplitude, frequency = chatter(t, flips[:, None])
    assert amplitude[0] == pytest.approx(0.003, rel=0.01) and frequency[0] == pytest.approx(500.0)
