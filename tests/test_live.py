"""LiveRun: the simulation thread behind the dashboard (commands in, snapshots out), without a browser."""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import pytest
from waiting import wait_for

from smc_core import ObserverGains, SimConfig, SmcGains
from smc_core.live import Apply, LiveRun, LiveSettings, Pause, Play, Reset, Step, steps_due
from smc_core.simulation import Simulation

SHORT = SimConfig(duration=3.0)  # as the paused fixture (conftest.py) runs


def test_steps_due_keeps_simulated_time_at_wall_time_times_speed():
    """steps_due asks for the steps that bring sim time to wall x speed, and gives up when far behind."""
    assert steps_due(0.010, 0.0, 1e-3, 1.0) == 10
    assert steps_due(0.010, 0.0, 1e-3, 0.5) == 5
    assert steps_due(0.010, 0.010, 1e-3, 1.0) == 0
    assert steps_due(0.010, 0.020, 1e-3, 1.0) == 0  # ahead: wait
    assert steps_due(1.0, 0.0, 1e-3, 1.0) == -1  # a second behind: re-anchor instead of racing
    assert steps_due(0.01, 0.0, 1e-3, math.inf) > 10**6


def commands_done(run: LiveRun):
    """The snapshot once every command submitted so far is applied: the run publishes after each
    batch of commands, so a Pause (nothing to do while paused) sent last shows up as a newer one."""
    seq = run.snapshot().seq
    run.submit(Pause())
    return wait_for(lambda: (s := run.snapshot()).seq > seq and s, what="the commands applied")


def test_step_command_advances_exactly_that_many_control_steps(paused):
    """While paused, Step(n) advances n control steps and nothing more."""
    paused.submit(Step(7))
    snap = wait_for(
        lambda: paused.snapshot().runs and paused.snapshot().runs[0].state.step == 7 and paused.snapshot()
    )
    assert commands_done(paused).runs[0].state.step == 7
    assert snap.t == pytest.approx(7 * SHORT.dt)
    assert [r.name for r in snap.runs] == ["smc", "usosmo"]


def test_play_pause_and_reset(paused):
    """Play runs, Pause freezes time, Reset goes back to t = 0 and keeps the play state."""
    paused.submit(Play())
    wait_for(lambda: paused.snapshot().t > 0.05)
    paused.submit(Pause())
    wait_for(lambda: paused.snapshot().status == "paused")
    t = paused.snapshot().t
    assert commands_done(paused).t == t
    paused.submit(Reset())
    wait_for(lambda: paused.snapshot().t == 0.0)
    assert paused.snapshot().status == "paused"


def test_simulated_time_never_runs_ahead_of_wall_time(model):
    """At speed 1 the simulation is paced: simulated time never exceeds the wall time elapsed."""
    run = LiveRun(LiveSettings(config=SHORT), model.copy(), playing=False).start()
    try:
        wait_for(lambda: run.snapshot() is not None and run.snapshot().status == "paused")
        start = time.perf_counter()
        run.submit(Play())
        for _ in range(10):
            time.sleep(0.05)
            assert run.snapshot().t <= time.perf_counter() - start + SHORT.dt
    finally:
        run.stop()


def test_gains_apply_live_and_mode_restarts(paused):
    """New gains reach the running simulations without a restart; a new mode restarts with other runs."""
    paused.submit(Step(50))
    wait_for(lambda: paused.snapshot().runs[0].state.step == 50)
    settings = paused.snapshot().settings
    new = dataclasses.replace(settings, config=dataclasses.replace(settings.config, smc=SmcGains(rho=2.0)))
    paused.submit(Apply(new))
    snap = wait_for(lambda: paused.snapshot().settings.config.smc.rho == 2.0 and paused.snapshot())
    assert snap.runs[0].state.step == 50  # not restarted
    assert all(config.smc.rho == 2.0 for config in paused.configs().values())
    paused.submit(Apply(dataclasses.replace(new, mode="usosmo")))
    snap = wait_for(lambda: [r.name for r in paused.snapshot().runs] == ["usosmo"] and paused.snapshot())
    assert snap.t == 0.0


def test_divergence_pauses_reports_and_reset_recovers(paused):
    """A diverging setting pauses with a message and one event; the thread lives; Reset recovers."""
    settings = paused.snapshot().settings
    wild = dataclasses.replace(
        settings, config=dataclasses.replace(SHORT, dt=0.01, smc=SmcGains(gamma=300.0))
    )
    paused.submit(Apply(wild))
    paused.submit(Play())
    snap = wait_for(lambda: paused.snapshot().status == "diverged" and paused.snapshot())
    assert "diverged at t =" in snap.message and "Reset" in snap.message
    events = paused.events()
    assert [e.kind for e in events] == ["diverged"]
    assert len(snap.runs[0].window["t"]) > 0  # the last good plots stay
    assert paused.alive
    paused.submit(Apply(settings))
    paused.submit(Reset())
    wait_for(lambda: paused.snapshot().status == "running" and paused.snapshot().t > 0.05)


def test_when_one_controller_diverges_the_others_stop_at_the_same_step(paused):
    """The runs take their steps together (an advance of several steps each): when the observer-fed
    law diverges (observer gains far too high) and the SMC does not, both logs end at one step."""
    settings = paused.snapshot().settings
    wild = dataclasses.replace(
        settings, config=dataclasses.replace(SHORT, observer=ObserverGains(pi1=3000.0, pi2=3e6))
    )
    paused.submit(Apply(wild))
    paused.submit(Step(400))  # (one Step of many steps: a few calls of advance)
    snap = wait_for(lambda: paused.snapshot().status == "diverged" and paused.snapshot())
    assert "USOSMO" in snap.message
    lengths = {name: len(log) for name, log in paused.logs().items()}
    assert len(lengths) == 2 and len(set(lengths.values())) == 1 and 0 < lengths["smc"] < 400, lengths
    paused.submit(Apply(settings))
    paused.submit(Reset())
    wait_for(lambda: paused.snapshot().status == "paused" and paused.snapshot().t == 0.0)


def test_an_exception_in_the_simulation_is_reported_not_fatal(paused, monkeypatch):
    """An unexpected exception in a step becomes status 'error' and an event; Reset recovers."""
    calls = {"n": 0}
    original = Simulation.advance

    def flaky(self, count):
        calls["n"] += 1
        if calls["n"] == 2:
            raise RuntimeError("boom")
        return original(self, count)

    monkeypatch.setattr(Simulation, "advance", flaky)
    paused.submit(Step(5))
    snap = wait_for(lambda: paused.snapshot().status == "error" and paused.snapshot())
    assert "RuntimeError: boom" in snap.message
    assert [e.kind for e in paused.events()] == ["error"]
    assert paused.alive
    paused.submit(Reset())
    paused.submit(Step(2))
    wait_for(lambda: paused.snapshot().status == "paused" and paused.snapshot().runs[0].state.step == 2)


def test_export_is_the_current_run_as_csv(paused):
    """export_csv gives one CSV per running controller, with one row per step taken so far."""
    paused.submit(Step(20))
    wait_for(lambda: paused.snapshot().runs[0].state.step == 20)
    files = paused.export_csv()
    assert set(files) == {"smc", "usosmo"}
    lines = files["usosmo"].strip().split("\n")
    assert lines[0].startswith("t,q1,q2,q3,q_des1") and len(lines) == 21


def test_exported_logs_end_at_the_same_step_when_one_simulation_is_ahead(paused):
    """The simulations advance one after the other: a copy taken between the two advances of a
    batch found the first a batch ahead (a Record zip with 10 240 and 10 244 rows, which Open
    recording refuses). The copies are cut back to the step both have reached."""
    paused.submit(Step(20))
    wait_for(lambda: paused.snapshot().runs[0].state.step == 20)
    first = paused._sims[0]
    first.advance(7)  # (as the simulation thread leaves it between two advances; the run is paused)
    assert len(first.log) == 27
    logs = paused.export_logs()
    assert [len(x) for x in logs] == [20, 20]
    assert (logs[0].matrix() == first.log.matrix()[:20]).all()
    assert {len(text.strip().split("\n")) for text in paused.export_csv().values()} == {21}


def test_change_robot_swaps_the_arm_and_restarts(model):
    """ChangeRobot hands the simulation a 6-joint arm: snapshots then carry its joints and key."""
    from smc_core.live import ChangeRobot, robot_key
    from smc_core.robots import get, load_model, robot_config

    run = LiveRun(LiveSettings(config=SHORT), model.copy(), playing=False).start()
    try:
        wait_for(lambda: run.snapshot() is not None and run.snapshot().status == "paused")
        spec = get("ur5")
        ur5 = load_model(spec)
        key = robot_key(ur5)
        config = dataclasses.replace(robot_config(spec, ur5), duration=3.0)
        run.submit(Apply(LiveSettings(config=SHORT)))  # stale settings for the old arm are harmless
        run.submit(ChangeRobot(ur5, LiveSettings(config=config)))
        run.submit(Apply(LiveSettings(config=SHORT)))  # sized for 3 joints: ignored, not an error
        run.submit(Step(3))
        snap = wait_for(lambda: run.snapshot().robot == key and run.snapshot().runs and run.snapshot())
        wait_for(lambda: run.snapshot().runs[0].state.step == 3)
        assert len(run.snapshot().joint_names) == 6 and run.snapshot().status == "paused"
        assert len(snap.runs[0].state.q) == 6
    finally:
        run.stop()


def test_an_arm_is_named_by_its_urdf_locks_and_end_effector(model):
    """Two arms of one URDF with different end-effector frames have different keys: a view redraws
    the arm (its grab handle hangs from the end effector's frame) when only the frame changes."""
    from smc_core import RobotModel
    from smc_core.live import robot_key

    other = RobotModel(model.path, ee_frame="forearm")
    assert robot_key(other) != robot_key(model) == robot_key(model.copy())


def test_references_are_computed_once_per_arm_task_and_grid(model, monkeypatch):
    """Reset, a gain change, a controller change and coming back to a dt reuse the cached reference."""
    import smc_core.live.run as live

    calls = []
    real = live.make_reference
    monkeypatch.setattr(live, "make_reference", lambda m, c: calls.append(c.dt) or real(m, c))
    run = LiveRun(LiveSettings(config=SHORT), model.copy(), playing=False).start()
    try:
        ready = lambda: run.snapshot() is not None and run.snapshot().status == "paused"  # noqa: E731
        wait_for(ready)
        coarse = dataclasses.replace(SHORT, dt=2e-3)
        for settings in (
            LiveSettings(config=coarse),
            LiveSettings(config=SHORT),
            LiveSettings(config=dataclasses.replace(SHORT, smc=SmcGains(beta=5.0))),
            LiveSettings(mode="smc", config=SHORT),
            LiveSettings(config=coarse),
        ):
            run.submit(Apply(settings))
            wait_for(lambda s=settings: ready() and run.snapshot().settings == s)
        run.submit(Reset())
        wait_for(ready)
        assert calls == [1e-3, 2e-3]
    finally:
        run.stop()


def test_a_slow_reference_does_not_block_the_simulation_thread(model, monkeypatch):
    """While a reference is being computed (here held back on purpose), commands still apply and
    snapshots still come; the run starts when the reference is there, with a Step sent meanwhile."""
    import threading

    import smc_core.live.run as live

    release = threading.Event()
    real = live.make_reference
    monkeypatch.setattr(live, "make_reference", lambda m, c: release.wait(20.0) and real(m, c))
    run = LiveRun(LiveSettings(config=SHORT), model.copy(), playing=False).start()
    try:
        wait_for(lambda: run.snapshot() is not None and run.snapshot().status == "preparing")
        changed = LiveSettings(config=dataclasses.replace(SHORT, smc=SmcGains(rho=0.5)), speed=2.0)
        run.submit(Apply(changed))
        run.submit(Step(5))
        wait_for(lambda: run.snapshot().settings == changed)  # applied while preparing
        assert run.snapshot().status == "preparing" and not run.snapshot().runs
        release.set()
        wait_for(lambda: run.snapshot().runs and run.snapshot().runs[0].state.step == 5)
        assert run.snapshot().status == "paused"
    finally:
        release.set()
        run.stop()


def test_plot_windows_keep_the_chattering_band_and_the_switching_rate_is_live(paused):
    """After 2 s of the SMC, the plotted torque window's band holds the log's min and max over its
    span, in at most plot_points buckets; a 0.1 s window is every sample; s switches hundreds of
    times a second."""
    settings = LiveSettings(mode="smc", config=SHORT)
    paused.submit(Apply(settings))
    paused.submit(Step(2000))
    snap = wait_for(
        lambda: paused.snapshot().runs and paused.snapshot().runs[0].state.step == 2000 and paused.snapshot()
    )
    window = snap.runs[0].window
    log = paused.export_logs()[0]
    first = round(float(window["t"][0]) / SHORT.dt) - int(window["stride"]) + 1  # its first bucket's start
    span = (log.array("t") >= first * SHORT.dt - 1e-9) & (log.array("t") <= window["t"][-1] + 1e-9)
    sim_tau = log.array("tau")[span]
    assert int(window["stride"]) > 1
    assert np.array_equal(window["tau_hi"].max(axis=0), sim_tau.max(axis=0))
    assert np.array_equal(window["tau_lo"].min(axis=0), sim_tau.min(axis=0))
    # The observer's error is decimated as a distance: its peak is the log's, not one of the
    # decimated δ and δ̂ (whose buckets keep their own extremes, not their difference's).
    sim_miss = np.abs(log.array("delta") - log.array("delta_hat"))[span]
    assert np.array_equal(window["estimation_error_hi"].max(axis=0), sim_miss.max(axis=0))
    assert len(window["t"]) <= 150 and np.all(np.diff(window["t"]) > 0)
    assert min(snap.runs[0].metrics["switch_rate"]) > 100.0
    short = dataclasses.replace(settings, plot_window=0.1)
    paused.submit(Apply(short))
    snap = wait_for(lambda: paused.snapshot().settings == short and paused.snapshot())
    assert len(snap.runs[0].window["t"]) == 100  # every sample of the last 0.1 s at 1 ms
    assert int(snap.runs[0].window["stride"]) == 1


def test_the_first_second_of_a_window_is_cut_for_one_second(model):
    """A 5 s window over a run that has gone 1 s has buckets sized for that second (8 steps at
    150 buckets), not for five (64): the reaching phase is drawn at the resolution it allows."""
    from smc_core.live.windows import PlotWindows

    sim = Simulation(SimConfig(duration=5.0, dt=1e-3), model)
    windows = PlotWindows(150)
    sim.advance(1000)
    early = windows.window("usosmo", sim.log, 5.0, 1e-3)
    sim.advance(4000)
    late = windows.window("usosmo", sim.log, 5.0, 1e-3)
    assert int(early["stride"]) == 8 and 100 <= len(early["t"]) <= 150
    assert int(late["stride"]) == 64 and len(late["t"]) <= 150


def test_cached_plot_buckets_equal_a_fresh_envelope_of_the_same_rows(model):
    """The window built from cached buckets (per packed block, and the open rows' whole buckets)
    equals the envelope of the rows it covers, as the log grows across block boundaries and by
    passes that end inside a bucket, and for a window that ends earlier (scrubbing back), which
    the open rows' cache does not fit."""
    from smc_core.decimate import envelope
    from smc_core.live.windows import PlotWindows, plot_columns

    config = SimConfig(duration=20.0, dt=1e-3)
    windows = PlotWindows(150)
    sim = Simulation(config, model)
    for steps, back in ((3000, 0), (5000, 0), (137, 0), (200, 0), (63, 0), (1, 0), (0, 900), (4100, 0),
                        (7000, 0), (0, 2500), (200, 0)):  # fmt: skip
        sim.advance(steps)
        end = len(sim.log) - back
        window = windows.window("usosmo", sim.log, 20.0, config.dt, end if back else None)
        stride = int(window["stride"])
        rows = sim.log.matrix()[:end]
        start = round(window["t"][0] / config.dt) - stride + 1
        env = envelope(
            np.arange(start, len(rows)), rows[start:, 0], plot_columns(sim.log, rows[start:]), stride
        )
        assert np.array_equal(window["t"], env.t)
        assert np.array_equal(window["tau"], env.mean[:, 6:9])
        assert np.array_equal(window["tau_lo"], env.lo[:, 6:9])
        assert np.array_equal(window["error_hi"], env.hi[:, 9:12])
        assert np.array_equal(window["estimation_error"], env.mean[:, 12:15])
        assert np.array_equal(window["abs_s_hi"], env.hi[:, 15:18])


def test_a_phase_trail_is_every_kth_row_of_its_seconds_ending_with_the_last(model):
    """The trail's rows, gathered from the log's blocks, are every k-th of the window's rows,
    ending with the newest (or with the row before `end`), with ė against the reference's v."""
    from smc_core.live.windows import phase_trail

    config = SimConfig(duration=20.0, dt=1e-3)
    sim = Simulation(config, model)
    for steps, end in ((50, None), (4000, None), (3000, None), (0, 6500), (0, 30), (2500, None)):
        sim.advance(steps)
        trail = phase_trail(sim.log, sim.reference.v, config.dt, 5.0, 90, end)
        rows = sim.log.matrix()[: end if end is not None else len(sim.log)][-5000:]
        if len(rows) > 90:
            every = -(-len(rows) // 90)
            rows = rows[(len(rows) - 1) % every :: every]
        c = sim.log.columns
        assert np.array_equal(trail["t"], rows[:, 0]) and len(rows) <= 90
        assert np.array_equal(trail["e"], rows[:, c("q")] - rows[:, c("q_des")])
        assert np.array_equal(
            trail["e_dot"], rows[:, c("v")] - sim.reference.v[np.rint(rows[:, 0] / 1e-3).astype(int)]
        )


def test_every_controller_runs_side_by_side(paused):
    """The "all" choice runs every registered law (SMC, USOSMO-SMC, super-twisting, computed-torque
    PD) from the same start, each with its plot window; the super-twisting run's torque varies far
    less than the SMC's, and the PD without robust terms tracks worst."""
    paused.submit(Apply(LiveSettings(mode="all", config=SHORT)))
    paused.submit(Step(1500))
    snap = wait_for(
        lambda: (s := paused.snapshot()).runs and len(s.runs) == 4 and s.runs[0].state.step == 1500 and s
    )
    assert [r.name for r in snap.runs] == ["smc", "usosmo", "sta", "ctc"]
    assert len({r.state.q for r in snap.runs}) == 4  # four different closed loops
    tv = {r.name: max(r.metrics["torque_tv_per_s"]) for r in snap.runs}
    assert tv["sta"] * 10 < tv["smc"], tv
    error = {r.name: max(r.metrics["rms_error_joint"]) for r in snap.runs}
    assert error["ctc"] > max(error[name] for name in ("smc", "usosmo", "sta")), error


def test_each_kind_of_command_has_one_handler_and_the_dispatch_is_a_table():
    """Every command the run takes (`live.commands.Command`) has its handler in `LiveRun._HANDLERS`,
    and `_apply` is a lookup in that table, not a chain of isinstance tests."""
    import ast
    import inspect
    import textwrap
    import typing

    from smc_core.live.commands import Command
    from smc_core.live.run import LiveRun

    assert set(LiveRun._HANDLERS) == set(typing.get_args(Command))
    assert len(set(LiveRun._HANDLERS.values())) == len(LiveRun._HANDLERS)
    tree = ast.parse(textwrap.dedent(inspect.getsource(LiveRun._apply)))
    assert not [
        n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "id", "") == "isinstance"
    ]


def test_a_view_can_wait_for_the_next_snapshot(paused):
    """wait_published returns once a snapshot newer than the one given is out (a Step publishes
    one), and returns at its timeout while a paused run publishes nothing, the snapshot unchanged."""
    seq = wait_for(lambda: (s := paused.snapshot()) is not None and s.status == "paused" and s).seq
    paused.wait_published(seq, 0.05)  # (paused: nothing new; it returns)
    assert paused.snapshot().seq == seq
    paused.submit(Step(1))
    paused.wait_published(seq, 30.0)
    assert paused.snapshot().seq > seq


def test_runs_that_share_publications_wake_whoever_waits_on_them(model):
    """A worker's runs announce to one Publications, which its sender waits on: a Step of either
    run ends the wait (a run's own wait_published still waits for its own snapshot)."""
    from smc_core.live.snapshots import Publications

    shared = Publications()
    runs = [
        LiveRun(LiveSettings(config=SHORT), model.copy(), playing=False, publications=shared).start()
        for _ in range(2)
    ]
    try:
        for run in runs:
            wait_for(lambda r=run: (s := r.snapshot()) is not None and s.status == "paused")
        seen = shared.count
        shared.wait_beyond(seen, 0.05)  # (both paused, nothing published: it returns at its timeout)
        assert shared.count == seen
        for run in reversed(runs):
            seen, before = shared.count, run.snapshot().seq
            run.submit(Step(1))
            shared.wait_beyond(seen, 30.0)
            assert shared.count > seen
            run.wait_published(before, 30.0)
            assert run.snapshot().seq > before
    finally:
        for run in runs:
            run.stop()
