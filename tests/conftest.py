"""Shared fixtures: one model and one default reference, built once per session (IK takes ~1 s); a
paused live run; a dashboard per test module (no browser: tests talk to it from Python or a socket)."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest
from waiting import wait_for

from smc_core import RobotModel, SimConfig, make_reference
from smc_core.live import LiveRun, LiveSettings

SHORT = SimConfig(duration=3.0)
"""The live runs' settings in the tests: the letter's, for 3 s."""


@pytest.fixture(scope="session")
def model() -> RobotModel:
    return RobotModel()


@pytest.fixture(scope="session")
def default_reference(model):
    return make_reference(model, SimConfig())


@pytest.fixture
def paused(model) -> Iterator[LiveRun]:
    """A LiveRun of SHORT that starts paused (so that tests step it deterministically)."""
    run = LiveRun(LiveSettings(config=SHORT), model.copy(), playing=False).start()
    wait_for(lambda: run.snapshot() is not None and run.snapshot().status == "paused")
    yield run
    run.stop()
    assert not run.alive


@pytest.fixture(scope="module")
def dash() -> Iterator[Any]:
    """The dashboard, paused, on a free loopback port (one per test module)."""
    from app.dashboard import Dashboard

    d = Dashboard(port=0, verbose=False, playing=False)
    wait_for(lambda: d.live.snapshot() is not None, 30.0, "first snapshot")
    yield d
    d.close()
