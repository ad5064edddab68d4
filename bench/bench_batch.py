"""Benchmark: what a run-step of the batch costs, against the dynamics alone and the single run.

    .venv/bin/python bench/bench_batch.py [--steps 2000] [--repeats 3] [--markdown FILE]

1. For B = 1, 16, 256, 1024 variants of the letter's run (USOSMO-SMC, rho spread over the batch),
   times `steps` control steps of BatchSimulation from t = 2.1 s, where the online metrics are
   summed (exact Cartesian errors included), in microseconds per run-step (wall time / (B x steps));
   beside it the floor: the two pinocchio calls a step needs (rneaInParallel, abaInParallel) on the
   same states, timed alone; and the single run's loop (Simulation).
2. The whole commands, each a fresh process, in turn `repeats` times (medians): `smc-sim run
   --controller usosmo` (the 20 s run) and `smc-sim sweep` of 12 x 12 variants of it; then
   `smc-sim tune` at its defaults (2000 candidates of 5 s runs), once.
pinocchio's batched calls run on one thread (the sweep's workers are processes).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
from report import Report, markdown_option  # (bench/report.py)

from smc_core import RobotModel, SimConfig, Simulation, SmcGains, batch_laws, laws, make_reference
from smc_core.batch import BatchSimulation

out = Report()
SMC_SIM = str(Path(sys.executable).with_name("smc-sim"))
RUN = [SMC_SIM, "run", "--controller", "usosmo"]
SWEEP = [SMC_SIM, "sweep", "--controller", "usosmo", "--vary", "rho=0.1:2:12", "--vary", "pi1=5:30:12"]
TUNE = [SMC_SIM, "tune"]  # (its defaults: 2000 candidates of 5 s runs, the SMC and the USOSMO-SMC)


def _floor(model: RobotModel, batch: BatchSimulation, steps: int) -> float:
    """us per run-step of the two pinocchio calls alone, on the batch's present states."""
    q = np.asfortranarray(batch.q)
    v = np.asfortranarray(batch.v)
    a, tau, acc = (np.zeros_like(q, order="F") for _ in range(3))
    start = time.perf_counter()
    for _ in range(steps):
        model.rnea_batch(q, v, a, tau)
        model.aba_batch(q, v, tau, acc)
    return (time.perf_counter() - start) / (steps * batch.B) * 1e6


def _whole(command: list[str], folder: str) -> float:
    start = time.perf_counter()
    subprocess.run([*command, "--out", folder], check=True, capture_output=True)
    return time.perf_counter() - start


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=2000, help="control steps per measurement (default: 2000)")
    ap.add_argument("--repeats", type=int, default=3, help="runs of each whole command (default: 3)")
    markdown_option(ap)
    args = ap.parse_args()
    laws.warm_up()
    batch_laws.warm_up()
    model = RobotModel()
    start_k = 2100  # t = 2.1 s: past STEADY_STATE_FROM, so every step sums the metrics
    base = SimConfig(controller="usosmo", duration=(start_k + args.steps) * 1e-3 + 0.1)
    ref = make_reference(model, base)
    out(
        f"# Batch benchmark ({platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, pinocchio {pin.__version__}, numpy {np.__version__}), "
        f"{args.steps} steps from t = 2.1 s, metrics summed\n"
    )
    singles = []
    for _ in range(3):  # (the median of three: one run's few milliseconds are at the machine's mercy)
        sim = Simulation(base, model, ref)
        sim.advance(start_k)
        start = time.perf_counter()
        sim.advance(args.steps)
        singles.append((time.perf_counter() - start) / args.steps * 1e6)
    single = statistics.median(singles)
    out("| B | us per run-step | the two pinocchio calls alone | share of the dynamics | vs the single run |")
    out("|---|---|---|---|---|")
    out(f"| single run (Simulation) | {single:.2f} | | | 1.0x |")
    for B in (1, 16, 256, 1024):
        configs = [
            dataclasses.replace(base, smc=SmcGains(rho=0.1 + 0.9 * i / max(1, B - 1))) for i in range(B)
        ]
        batch = BatchSimulation(configs, model, ref)
        for _ in range(start_k):
            batch.step()
        start = time.perf_counter()
        for _ in range(args.steps):
            batch.step()
        per = (time.perf_counter() - start) / (args.steps * B) * 1e6
        floor = _floor(model, batch, args.steps)
        out(f"| {B} | {per:.2f} | {floor:.2f} | {floor / per:.0%} | {single / per:.1f}x |")
    out()
    out(f"# The whole commands, fresh processes in turn, median of {args.repeats}\n")
    runs, sweeps = [], []
    with tempfile.TemporaryDirectory() as folder:
        for i in range(args.repeats):
            runs.append(_whole(RUN, f"{folder}/run{i}"))
            sweeps.append(_whole(SWEEP, f"{folder}/sweep{i}"))
    run, sweep = statistics.median(runs), statistics.median(sweeps)
    out("| command | wall time [s] | against the run |")
    out("|---|---|---|")
    out(f"| `smc-sim run --controller usosmo` (the 20 s run) | {run:.2f} | 1.0x |")
    out(f"| `smc-sim sweep`, 12 × 12 variants of it (rho × pi1) | {sweep:.2f} | {sweep / run:.1f}x |")
    with tempfile.TemporaryDirectory() as folder:
        tune = _whole(TUNE, f"{folder}/tune")
    out(f"| `smc-sim tune`: 2000 candidates of 5 s runs (10 M run-steps) | {tune:.2f} | {tune / run:.1f}x |")
    out.save(args.markdown)


if __name__ == "__main__":
    main()
