"""The live run's instruments: kick and push the arm, scrub back and resume, pin and compare."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from waiting import wait_for

from smc_core import ObserverGains, SimConfig, Simulation
from smc_core.external import Kick as KickAt
from smc_core.live import Kick, LiveRun, LiveSettings, Pause, Pin, Pull, Reset, Resume, Seek, Step, Unpin

SHORT = SimConfig(duration=3.0)  # as the paused fixture (conftest.py) runs


def _at(run: LiveRun, step: int):
    return wait_for(lambda: (s := run.snapshot()) and s.runs and s.t_end == pytest.approx(step * 1e-3) and s)


def test_a_kick_in_the_live_run_logs_what_the_same_kick_headless_logs(paused, model, default_reference):
    """Step to 0.6 s, kick joint 2 with 0.4 N m s, step on: each controller's log equals a headless
    run with --kick 0.6:2:0.4, to the bit."""
    paused.submit(Step(600))
    _at(paused, 600)
    paused.submit(Kick(2, 0.4))
    paused.submit(Step(400))
    _at(paused, 1000)
    live = {name: log.matrix() for name, log in paused.logs().items()}
    for name, rows in live.items():
        cfg = dataclasses.replace(SHORT, controller=name, kicks=(KickAt(0.6, 2, 0.4),))
        sim = Simulation(cfg, model, default_reference)
        sim.advance(1000)
        assert np.array_equal(sim.log.matrix(), rows), name
        assert rows[600, sim.log.columns("tau_ext")].tolist() == [0.0, 400.0, 0.0]


def test_a_pull_pushes_every_arm_and_letting_go_stops(paused, model):
    paused.submit(Step(100))
    snap = _at(paused, 100)
    target = np.array(snap.runs[0].ee) + np.array([0.0, 0.0, 0.08])
    paused.submit(Pull(tuple(target.tolist()), stiffness=300.0))
    paused.submit(Step(200))
    snap = _at(paused, 300)
    for run in snap.runs:
        assert np.linalg.norm(run.push_force) > 1.0 and np.abs(run.tau_ext).max() > 0.1, run.name
    paused.submit(Pull(None))
    paused.submit(Step(5))
    snap = _at(paused, 305)
    assert all(r.tau_ext == (0.0, 0.0, 0.0) and r.push_force == (0.0, 0.0, 0.0) for r in snap.runs)


def test_scrubbing_shows_the_logged_state_and_resume_branches_from_it(paused):
    paused.submit(Step(800))
    _at(paused, 800)
    paused.submit(Seek(0.25))
    snap = wait_for(lambda: (s := paused.snapshot()).scrubbing and s)
    assert snap.t == pytest.approx(0.25) and snap.t_end == pytest.approx(0.8)
    for run in snap.runs:
        assert run.state.q == tuple(paused.logs()[run.name].array("q")[250].tolist())
        assert run.window["t"][-1] == pytest.approx(0.25) and run.phase["t"][-1] == pytest.approx(0.25)
        assert run.ee_trail is not None and len(run.ee_trail) > 10
    paused.submit(Step(10))  # forward through the log, not simulating
    snap = wait_for(lambda: (s := paused.snapshot()).t == pytest.approx(0.26) and s)
    assert snap.t_end == pytest.approx(0.8)
    paused.submit(Resume())
    paused.submit(Pause())  # applied in the same batch: no step is taken between the two
    snap = wait_for(lambda: (s := paused.snapshot()) and not s.scrubbing and s.status == "paused" and s)
    assert snap.t_end == pytest.approx(0.26)
    assert [len(log) for log in paused.logs().values()] == [260, 260]  # the later steps were forgotten


@pytest.mark.parametrize("how", ["finished", "diverged"])
def test_resume_branches_a_run_that_had_finished_or_diverged(model, how):
    """Resume from here goes on from the shown instant, not from t = 0, even after the end of a
    run that does not loop, or after a divergence."""
    cfg = (
        SHORT if how == "finished" else dataclasses.replace(SHORT, dt=5e-3, observer=ObserverGains(pi1=100.0))
    )
    run = LiveRun(LiveSettings(config=cfg, loop=False, mode="usosmo"), model.copy(), playing=False).start()
    try:
        wait_for(lambda: run.snapshot() is not None and run.snapshot().status == "paused")
        run.submit(Step(cfg.steps + 1))  # one more than the run has: it finishes
        stopped = wait_for(lambda: (s := run.snapshot()).status == how and s, 20.0, how)
        run.submit(Seek(0.5 * stopped.t_end))
        run.submit(Resume())
        run.submit(Pause())
        snap = wait_for(lambda: (s := run.snapshot()).status == "paused" and not s.scrubbing and s, 10.0)
        assert snap.t_end == pytest.approx(round(0.5 * stopped.t_end / cfg.dt) * cfg.dt)
    finally:
        run.stop()


def test_the_reaching_time_of_any_stretch_is_the_metrics_one():
    """ReachTracker keeps each packed block's part: for any end (scrubbing) it equals
    metrics.reach_time of the rows before it."""
    from smc_core.live.windows import ReachTracker
    from smc_core.log import CHUNK, RunLog
    from smc_core.metrics import reach_time

    rng = np.random.default_rng(0)
    n_rows = 3 * CHUNK + 500
    s = np.where(rng.random((n_rows, 3)) < 0.001, 1.0, 0.001)
    s[-1, 2] = 1.0
    rows = np.zeros((n_rows, 31))
    rows[:, 0] = np.arange(n_rows) * 1e-3
    log = RunLog(3, "smc", has_estimate=False)
    rows[:, log.columns("s")] = s
    for r in rows:
        log.append(r.tolist())
    tracker = ReachTracker(0.03)
    for end in (None, 10, CHUNK, CHUNK + 7, 2 * CHUNK + 100, n_rows - 1, n_rows, 5):
        e = n_rows if end is None else end
        got = tracker.reach_time("smc", log, 1e-3, end)
        want = reach_time(rows[:e, 0], s[:e], 0.03)
        assert got == pytest.approx(want), end


def test_a_pinned_run_repeated_with_the_same_settings_draws_on_itself(paused):
    """Pin after 1.5 s, Reset and run again: the pinned trace is the current one wherever both
    exist, and the metrics' ratio is 1."""
    paused.submit(Step(1500))
    _at(paused, 1500)
    paused.submit(Pin())
    paused.submit(Reset())
    paused.submit(Step(1200))
    snap = _at(paused, 1200)
    assert snap.pinned_at == pytest.approx(1.5)
    for run in snap.runs:
        assert run.pinned is not None
        same = ~np.isnan(run.pinned["tau"][:, 0])
        assert same.sum() > 0.9 * len(same)
        assert np.array_equal(run.pinned["tau"][same], run.window["tau"][same])
        assert run.pinned_metrics["rms_error_joint"] == run.metrics["rms_error_joint"]
    from app.text.markdown import metrics_markdown

    table = metrics_markdown(snap, 3.0)
    assert table.count("(about the same)") >= 4 and "pinned at t = 1.5 s" in table, table
    paused.submit(Unpin())
    paused.submit(Step(1))
    snap = _at(paused, 1201)
    assert snap.pinned_at is None and all(r.pinned is None for r in snap.runs)


def test_the_live_readouts_include_the_reaching_time(paused):
    paused.submit(Step(1000))
    snap = _at(paused, 1000)
    for run in snap.runs:
        reach = run.metrics["reach_time"]
        assert len(reach) == 3 and all(r is not None and 0.0 < r < 0.5 for r in reach), (run.name, reach)
        assert len(run.metrics["max_abs_s"]) == 3


def test_bad_kicks_and_pulls_are_refused_and_the_run_goes_on(paused):
    paused.submit(Kick(7, 1.0))
    paused.submit(Kick(1, float("nan")))
    paused.submit(Pull((float("inf"), 0.0, 0.0)))
    paused.submit(Pull("nonsense"))  # type: ignore[arg-type]
    paused.submit(Step(3))
    snap = _at(paused, 3)
    assert snap.status == "paused"
    assert sum("refused" in e.message for e in paused.events()) == 4
