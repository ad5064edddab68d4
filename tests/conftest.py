"""Shared fixtures: one model and one default reference, built once per session (IK takes ~1 s)."""

from __future__ import annotations

import pytest

from smc_core import RobotModel, SimConfig, make_reference


@pytest.fixture(scope="session")
def model() -> RobotModel:
    return RobotModel()


@pytest.fixture(scope="session")
def default_reference(model):
    return make_reference(model, SimConfig())
