"""Headless experiments: run one or both controllers on the same task and summarise them.

A run that diverges keeps its log up to the step where it stopped; its result says where
(`diverged`), and its metrics cover what was simulated. Results hold no timing: the same settings
give the same metrics, to the bit (the wall time is a separate field, for printing).
"""

from __future__ import annotations

import contextlib
import dataclasses
import multiprocessing
import signal
import threading
import time
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from . import laws
from .controllers import LETTERS_PAIR
from .errors import SimulationDiverged
from .log import RunLog
from .metrics import STEADY_STATE_FROM, RunMetrics, sliding_metrics, summarize
from .model import RobotModel
from .reference import Reference
from .simulation import ControllerName, SimConfig, Simulation, make_reference
from .workers import exit_with_parent


class RunSummary(NamedTuple):
    """A run summed up without its arrays (`write_runs`; `RunResult.summary`)."""

    name: str
    """Controller short name ("smc", "usosmo")."""
    config: SimConfig
    """The settings it ran with."""
    metrics: RunMetrics
    """metrics.json's entry (see RunResult.metrics)."""
    wall_time_s: float
    """How long the simulation took [s] (varies from run to run: not part of the metrics)."""
    diverged: SimulationDiverged | None
    """Where the run blew up, or None."""


class RunResult(NamedTuple):
    """One finished (or diverged) run."""

    name: str
    """Controller short name ("smc", "usosmo")."""
    config: SimConfig
    """The settings it ran with."""
    log: RunLog
    """Every control step taken."""
    ee: np.ndarray
    """End-effector positions of the logged q, (N, 3) [m]."""
    ee_des: np.ndarray
    """End-effector positions of q_des, (N, 3) [m]."""
    metrics: RunMetrics
    """metrics.json's entry: steps, metrics_from_s, diverged, the steady-state metrics (empty lists,
    with a note, when no sample is at t >= metrics_from_s)."""
    wall_time_s: float
    """How long the simulation took [s] (varies from run to run: not part of the metrics)."""
    diverged: SimulationDiverged | None
    """Where the run blew up, or None."""

    def summary(self) -> RunSummary:
        """This run without its log and positions."""
        return RunSummary(self.name, self.config, self.metrics, self.wall_time_s, self.diverged)

    def write_csv(self, path) -> None:
        """The log as CSV, written atomically (columns of `smc-sim run`)."""
        self.log.write_csv(path, self.ee, self.ee_des)

    def write_csv_to(self, f) -> None:
        """Write the log as CSV to a text stream (columns of `smc-sim run`)."""
        self.log.write_csv_to(f, self.ee, self.ee_des)


def run_metrics(
    log: RunLog,
    ee: np.ndarray,
    ee_des: np.ndarray,
    *,
    uses_observer: bool,
    metrics_from: float = STEADY_STATE_FROM,
    diverged: SimulationDiverged | None = None,
) -> RunMetrics:
    """metrics.json's entry for one run (see RunResult.metrics)."""
    out: RunMetrics = {"steps": len(log), "metrics_from_s": metrics_from}
    out["diverged"] = (
        None
        if diverged is None
        else {"t": diverged.t, "joint": diverged.joint + 1, "value": _json_float(diverged.value)}
    )
    t = log.array("t")
    out.update(sliding_metrics(t, log.array("s"), t_from=metrics_from))
    if not np.any(t >= metrics_from):
        out["rms_error_joint"], out["max_error_joint"] = [], []
        out["rms_error_cartesian"], out["torque_tv_per_s"] = [], []
        if uses_observer:
            out["rms_estimation_error"] = []
        last = float(t[-1]) if len(t) else 0.0
        out["note"] = f"no steady-state metrics: the log ends at t = {last:g} s, before {metrics_from:g} s"
        return out
    out.update(
        summarize(
            t,
            log.array("q"),
            log.array("q_des"),
            log.array("tau"),
            ee,
            ee_des,
            log.array("delta") if uses_observer else None,
            log.array("delta_hat") if uses_observer else None,
            t_from=metrics_from,
            tau_applied=log.array("tau_applied") if log.real else None,
        )
    )
    return out


def _json_float(x: float) -> float | str:
    """JSON has no inf or nan: write those as text."""
    return x if np.isfinite(x) else str(x)


def run_controllers(
    config: SimConfig,
    controllers: Sequence[ControllerName] = LETTERS_PAIR,
    model: RobotModel | None = None,
    *,
    metrics_from: float = STEADY_STATE_FROM,
    csv_dir: Path | None = None,
    workers: int = 1,
) -> list[RunResult]:
    """Run each controller from the same start on the same reference (computed once).

    A controller that diverges stops there; the others still run to the end. With `csv_dir`, each
    run's log is also written there as `<name>.csv`. With `workers` > 1 (and a platform that can
    fork), the controllers run in that many processes at once (this one included), each simulating
    and writing its CSV; the results are the same to the bit.
    """
    return _run_all(config, controllers, model, metrics_from, csv_dir, workers, summaries=False)


def write_runs(
    config: SimConfig,
    controllers: Sequence[ControllerName],
    model: RobotModel | None,
    csv_dir: Path,
    *,
    metrics_from: float = STEADY_STATE_FROM,
    workers: int = 1,
) -> list[RunSummary]:
    """`run_controllers` for a caller that needs the CSVs in `csv_dir` and not the logs in memory
    (`smc-sim run`): each run is summed up as its RunSummary, and a worker sends only that back
    (the log of the letter's run is 5 MB to pickle, send and unpickle: 0.04 s)."""
    return _run_all(config, controllers, model, metrics_from, csv_dir, workers, summaries=True)


def _run_all(
    config: SimConfig,
    controllers: Sequence[ControllerName],
    model: RobotModel | None,
    metrics_from: float,
    csv_dir: Path | None,
    workers: int,
    *,
    summaries: bool,
) -> list[Any]:
    """The runs of `run_controllers` (RunResults) or `write_runs` (`summaries`: RunSummaries); their
    declared return types are what the callers check."""
    model = model if model is not None else RobotModel()
    forking = workers > 1 and len(controllers) > 1 and "fork" in multiprocessing.get_all_start_methods()
    if not forking:
        with _interrupts_deferred():
            laws.warm_up()  # numba's start-up, as in the forking path
        reference = make_reference(model, config)
        return [
            _run_one(model, job, summaries)
            for job in _jobs(config, controllers, reference, metrics_from, csv_dir)
        ]
    context = multiprocessing.get_context("fork")
    spec = (str(model.path), model.ee_frame, dict(model.lock))
    reference = reference_while_warming(model, config)
    first, *rest = _jobs(config, controllers, reference, metrics_from, csv_dir)
    # This process runs the first controller itself, and workers the others meanwhile.
    with ProcessPoolExecutor(
        max_workers=min(workers - 1, len(rest)), mp_context=context, initializer=_worker_start
    ) as pool:
        with _interrupts_deferred():  # the workers fork here
            others = [pool.submit(_run_in_worker, spec, job, summaries) for job in rest]
        mine = _run_one(model, first, summaries)
        return [mine, *(f.result() for f in others)]


def reference_while_warming(model: RobotModel, config: SimConfig) -> Reference:
    """The run's reference, computed in a forked child while this process loads numba's laws
    (`laws.warm_up`): the first thing a process does that forks workers after (they inherit the
    loaded laws). Where fork is missing, one after the other.

    numba's start-up is ~0.3 s (its import, and loading the cached laws), the IK ~0.2 s.
    (Importing smc_core imports no numba, so that the child is forked without it, sooner.)
    """
    if "fork" not in multiprocessing.get_all_start_methods():
        laws.warm_up()
        return make_reference(model, config)
    spec = (str(model.path), model.ee_frame, dict(model.lock))
    context = multiprocessing.get_context("fork")
    with ProcessPoolExecutor(1, mp_context=context, initializer=_worker_start) as helper:
        with _interrupts_deferred():
            pending = helper.submit(_reference_in_worker, spec, config)
            laws.warm_up()
        return pending.result()


def _jobs(
    config: SimConfig,
    controllers: Sequence[ControllerName],
    reference: Reference,
    metrics_from: float,
    csv_dir: Path | None,
) -> list[tuple]:
    return [
        (dataclasses.replace(config, controller=name), reference, metrics_from, csv_dir)
        for name in controllers
    ]


@contextlib.contextmanager
def _interrupts_deferred() -> Iterator[None]:
    """Hold Ctrl-C (SIGINT) and SIGTERM back until the block ends, then raise them as usual.

    numba's loader and multiprocessing's fork run Python callbacks from C and in finalizers: an
    exception a signal handler raises inside one is printed as "Exception ignored" and lost (the
    run then ignores the signal), or leaves CPython set to end the process by SIGINT (exit code -2,
    not 130) although the CLI handled it.
    """
    main = threading.current_thread() is threading.main_thread()
    if main and hasattr(signal, "pthread_sigmask"):
        held = {signal.SIGINT, signal.SIGTERM}
        signal.pthread_sigmask(signal.SIG_BLOCK, held)
        try:
            yield
        finally:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, held)  # a pending one fires here
    else:
        yield


def _worker_start() -> None:
    """A forked worker: Ctrl-C is its parent's to handle (which then ends the pool), and the
    worker ends with its parent. It was forked with SIGINT and SIGTERM held: let them through."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
    exit_with_parent()


def _model(spec: tuple[str, str, dict]) -> RobotModel:
    path, ee_frame, lock = spec
    return RobotModel(path, ee_frame=ee_frame, lock=lock)


def _reference_in_worker(spec: tuple[str, str, dict], config: SimConfig) -> Reference:
    return make_reference(_model(spec), config)


def _run_in_worker(spec: tuple[str, str, dict], job: tuple, summaries: bool) -> RunResult | RunSummary:
    return _run_one(_model(spec), job, summaries)


def _run_one(model: RobotModel, job: tuple, summaries: bool) -> RunResult | RunSummary:
    cfg, reference, metrics_from, csv_dir = job
    sim = Simulation(cfg, model, reference)
    start = time.perf_counter()
    try:
        log = sim.run()
    except SimulationDiverged:
        log = sim.log
    wall = time.perf_counter() - start
    ee = model.ee_positions(log.array("q"))
    ee_des = model.ee_positions(reference.q[: len(log)])
    metrics = run_metrics(
        log, ee, ee_des, uses_observer=sim.uses_observer, metrics_from=metrics_from, diverged=sim.diverged
    )
    result = RunResult(cfg.controller, cfg, log, ee, ee_des, metrics, wall, sim.diverged)
    if csv_dir is not None:
        with open(Path(csv_dir) / f"{cfg.controller}.csv", "w", newline="", encoding="utf-8") as f:
            result.write_csv_to(f)
    return result.summary() if summaries else result
