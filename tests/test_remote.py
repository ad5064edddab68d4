"""RemoteRun: a LiveRun in a worker process, used through the same interface (smc_core.live.remote)."""

from __future__ import annotations

import contextlib
import os
import pickle
import shutil
import signal
import threading
import time
from collections.abc import Iterator

import numpy as np
import pytest
from waiting import scaled, wait_for

from smc_core import DEFAULT_URDF, RobotModel, SimConfig, WorkersLost
from smc_core.live import Apply, LiveRun, LiveSettings, Play, Reset, RunWorkers, Step
from smc_core.live.remote import HEARTBEAT, thicken, thin

SHORT = SimConfig(duration=3.0)
OPTIONS = {"plot_points": 128, "plot_hz": 5.0, "playing": False}


@pytest.fixture(scope="module")
def pool() -> Iterator[RunWorkers]:
    workers = RunWorkers(1)
    yield workers
    workers.close()


def _at_step(run, k: int):
    """The run's snapshot once it shows step k, paused."""
    return wait_for(
        lambda: (s := run.snapshot()) is not None and s.runs and s.runs[0].state.step == k and s,
        60.0,
        f"step {k}",
    )


def _stepped(run, k: int):
    wait_for(lambda: (s := run.snapshot()) is not None and s.status == "paused", 60.0, "paused")
    run.submit(Step(k))
    return _at_step(run, k)


def test_a_remote_run_shows_what_the_same_live_run_shows(pool, model):
    """Stepped alike, a run in a worker process and one in this process publish the same states,
    plot windows, metrics and phase trails, and answer the same CSV and zoom detail."""
    started = time.monotonic()
    local = LiveRun(LiveSettings(config=SHORT), model.copy(), **OPTIONS).start()
    remote = pool.run(LiveSettings(config=SHORT), model.copy(), **OPTIONS).start()
    try:
        a, b = _stepped(local, 700), _stepped(remote, 700)
        assert remote.alive and [r.name for r in b.runs] == ["smc", "usosmo"]
        assert (a.status, a.t, a.robot, a.joint_names) == (b.status, b.t, b.robot, b.joint_names)
        np.testing.assert_array_equal(a.path, b.path)
        for ra, rb in zip(a.runs, b.runs, strict=True):
            assert ra.state == rb.state and ra.ee == rb.ee and ra.metrics == rb.metrics
            assert ra.window.keys() == rb.window.keys() and len(ra.window["t"]) > 50
            for key in ra.window:
                np.testing.assert_array_equal(ra.window[key], rb.window[key], err_msg=key)
            for key in ra.phase:
                np.testing.assert_array_equal(ra.phase[key], rb.phase[key], err_msg=key)
        assert local.export_csv() == remote.export_csv()
        za, zb = local.detail_windows(0.2, 0.4, 500), remote.detail_windows(0.2, 0.4, 500)
        assert za.keys() == zb.keys() == {"smc", "usosmo"}
        for name in za:
            for key in za[name]:
                np.testing.assert_array_equal(za[name][key], zb[name][key])
        assert [x.controller for x in remote.export_logs()] == ["smc", "usosmo"]
        assert len(remote.logs()["smc"]) == len(local.logs()["smc"]) == 700  # (a row per step)
        # Each is stamped when its own run published it, on the clock every process shares: the
        # worker's snapshot was published before this process read it, and after the run started.
        assert started < a.published < time.monotonic() and started < b.published < time.monotonic()
        remote.submit(Step(1))
        remote.wait_published(b.seq, 30.0)  # (the worker's next snapshot wakes a view that waits)
        assert remote.snapshot().seq > b.seq
        assert _at_step(remote, 701).published > b.published
    finally:
        local.stop()
        remote.stop()
    assert not remote.alive


def test_what_did_not_change_is_not_sent_again_and_is_the_same_object():
    """A snapshot whose plot windows, path and settings are the previous one's goes thinner and
    comes back with the previous one's very objects (the views redraw on a new object)."""
    run = LiveRun(LiveSettings(config=SHORT), RobotModel(), **{**OPTIONS, "playing": True}).start()
    seen = []

    def same_windows():  # two snapshots in a row of a playing run (30 a second) between two redraws
        snap = run.snapshot()
        if snap is not None and snap.t > 0.3 and (not seen or snap.seq != seen[-1].seq):
            seen.append(snap)
        return len(seen) > 1 and seen[-1].runs[0].window is seen[-2].runs[0].window and seen[-2:]

    try:
        first, second = wait_for(same_windows, 30.0, "two snapshots with the same windows")
    finally:
        run.stop()
    assert second.runs[0].state != first.runs[0].state  # (a newer state)
    thinned = thin(second, first)
    assert len(pickle.dumps(thinned)) < len(pickle.dumps(second)) / 5
    here = thicken(pickle.loads(pickle.dumps(first)), None)
    back = thicken(pickle.loads(pickle.dumps(thinned)), here, seq_base=100)
    assert back.seq == second.seq + 100
    for new, old in zip(back.runs, here.runs, strict=True):
        assert new.window is old.window and new.phase is old.phase
        assert new.state == second.runs[0 if new.name == "smc" else 1].state
    assert back.path is here.path and back.settings == second.settings


def test_a_run_whose_worker_dies_says_so_and_reset_starts_it_over(model):
    """Killing the worker process puts its run in "error" with a sentence that says why (nothing
    hangs, the calls raise); Reset starts the run over, with its settings, on a new worker."""
    workers = RunWorkers(1)
    try:
        run = workers.run(LiveSettings(config=SHORT), model.copy(), **OPTIONS).start()
        before = _stepped(run, 30)
        (pid,) = workers.pids
        os.kill(pid, signal.SIGKILL)
        lost = wait_for(lambda: (s := run.snapshot()).status == "error" and s, 20.0, "the error")
        assert "worker process" in lost.message and "exit code -9" in lost.message
        assert any(e.kind == "error" for e in run.events())
        with pytest.raises(Exception, match="worker process"):
            run.export_csv()
        run.submit(Reset())
        run.submit(Play())
        again = wait_for(lambda: (s := run.snapshot()).status == "running" and s.t > 0.1 and s, 60.0, "again")
        assert again.seq > lost.seq > before.seq  # the views see newer snapshots
        assert workers.pids != [pid]
        assert again.settings.config == before.settings.config
    finally:
        workers.close()


def test_a_worker_that_stops_answering_is_declared_lost_and_nobody_waits_on_it(model):
    """A worker process that stops answering (SIGSTOP) is declared lost within HEARTBEAT: a call to
    its run raises instead of hanging, commands to it do not block, its run says so, and a run on
    the other worker advances meanwhile."""
    workers = RunWorkers(2)
    stopped = None
    try:
        settings = LiveSettings(config=SimConfig(duration=60.0))
        hung, other = (workers.run(settings, model.copy(), **{**OPTIONS, "playing": True}) for _ in "ab")
        hung.start(), other.start()
        assert hung._worker is not other._worker  # (one run per worker)
        for run in (hung, other):
            wait_for(lambda r=run: (s := r.snapshot()) is not None and s.status == "running", 60.0, "running")
        stopped = hung._worker.process.pid
        os.kill(stopped, signal.SIGSTOP)
        outcome: list = []

        def call() -> None:
            try:
                outcome.append(hung.export_csv())
            except Exception as exc:
                outcome.append(exc)

        def commands() -> None:  # (some 1.6 MB: more than its pipe holds while it reads nothing)
            for _ in range(1000):
                hung.submit(Apply(settings))

        caller = threading.Thread(target=call, daemon=True)
        sender = threading.Thread(target=commands, daemon=True)
        caller.start(), sender.start()
        t0 = other.snapshot().t
        wait_for(lambda: other.snapshot().t > t0 + 1.0, 30.0, "the other worker's run advancing")
        sender.join(scaled(5.0))
        assert not sender.is_alive(), "commands to a silent worker blocked their sender"
        caller.join(scaled(HEARTBEAT + 5.0))
        assert not caller.is_alive(), "a call to a silent worker hung"
        (error,) = outcome
        assert isinstance(error, WorkersLost) and "did not answer for" in str(error)
        lost = wait_for(lambda: (s := hung.snapshot()).status == "error" and s, 10.0, "its run told")
        assert "did not answer for" in lost.message
        t1 = other.snapshot().t
        wait_for(lambda: other.snapshot().t > t1, 10.0, "the other run still advancing")
    finally:
        if stopped is not None:
            with contextlib.suppress(ProcessLookupError):
                os.kill(stopped, signal.SIGCONT)
        workers.close()


def test_a_run_that_cannot_open_fails_alone(pool, tmp_path):
    """A model whose URDF is gone by the time the worker builds it fails that run with a sentence;
    another run in the same worker goes on."""
    urdf = tmp_path / "arm.urdf"
    shutil.copy(DEFAULT_URDF, urdf)
    for mesh in DEFAULT_URDF.parent.iterdir():
        if mesh != DEFAULT_URDF:
            (tmp_path / mesh.name).symlink_to(mesh)
    doomed_model = RobotModel(urdf)
    urdf.unlink()
    other = pool.run(LiveSettings(config=SHORT), RobotModel(), **OPTIONS).start()
    doomed = pool.run(LiveSettings(config=SHORT), doomed_model, **OPTIONS).start()
    try:
        failed = wait_for(lambda: (s := doomed.snapshot()) is not None and s.status == "error" and s, 30.0)
        assert "could not start" in failed.message and "not found" in failed.message
        assert _stepped(other, 20).runs[0].state.step == 20
    finally:
        other.stop()
        doomed.stop()
