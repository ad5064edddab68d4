"""Headless experiments: run one or both controllers on the same task and summarise them."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from .log import RunLog
from .metrics import summarize
from .model import RobotModel
from .simulation import SimConfig, Simulation, make_reference


class RunResult(NamedTuple):
    """One finished run."""

    name: str
    """Controller short name ("smc", "usosmo")."""
    config: SimConfig
    """The settings it ran with."""
    log: RunLog
    """Every control step."""
    ee: np.ndarray
    """End-effector positions of the logged q, (N, 3) [m]."""
    ee_des: np.ndarray
    """End-effector positions of q_des, (N, 3) [m]."""
    metrics: dict
    """Steady-state metrics (metrics.summarize) plus steps and wall_time_s."""

    def write_csv(self, path) -> None:
        """The log as CSV, written atomically (columns of `smc-sim run`)."""
        self.log.write_csv(path, self.ee, self.ee_des)


def run_controllers(
    config: SimConfig,
    controllers: Sequence[str] = ("smc", "usosmo"),
    model: RobotModel | None = None,
) -> list[RunResult]:
    """Run each controller from the same start on the same reference (computed once)."""
    model = model if model is not None else RobotModel()
    reference = make_reference(model, config)
    ee_des = model.ee_positions(reference.q[: config.steps])
    results = []
    for name in controllers:
        cfg = dataclasses.replace(config, controller=name)
        sim = Simulation(cfg, model, reference)
        start = time.perf_counter()
        log = sim.run()
        wall = time.perf_counter() - start
        ee = model.ee_positions(log.array("q"))
        metrics = summarize(
            log.array("t"),
            log.array("q"),
            log.array("q_des"),
            log.array("tau"),
            ee,
            ee_des,
            log.array("delta") if sim.uses_observer else None,
            log.array("delta_hat") if sim.uses_observer else None,
        )
        metrics["steps"] = len(log)
        metrics["wall_time_s"] = wall
        results.append(RunResult(name, cfg, log, ee, ee_des, metrics))
    return results
