"""Benchmark: batched simulation cost per run-step against the single-run loop.

    .venv/bin/python bench/bench_batch.py [--steps 2000]

For B = 1, 16, 256, 1024 variants of the letter's run (USOSMO-SMC, rho spread over the batch),
times `steps` control steps of BatchSimulation (online metrics, exact Cartesian errors included)
and reports microseconds per run-step (wall time / (B x steps)); the same for Simulation, one run.
pinocchio's batched calls run on one thread (on two cores, threads cost more than they save here).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import time

import numpy as np
import pinocchio as pin
from report import Report, markdown_option  # (bench/report.py)

from smc_core import RobotModel, SimConfig, Simulation, SmcGains, make_reference
from smc_core.batch import BatchSimulation

out = Report()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=2000, help="control steps per measurement (default: 2000)")
    markdown_option(ap)
    args = ap.parse_args()
    model = RobotModel()
    base = SimConfig(duration=args.steps * 1e-3 + 2.5)  # past t = 2 s, so the metrics accumulate
    ref = make_reference(model, base)
    out(
        f"# Batch benchmark ({platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, pinocchio {pin.__version__}, numpy {np.__version__}), "
        f"{args.steps} steps from t = 1 s\n"
    )
    sim = Simulation(base, model, ref)
    sim.advance(1000)
    start = time.perf_counter()
    sim.advance(args.steps)
    single = (time.perf_counter() - start) / args.steps * 1e6
    out("| B | us per run-step | vs the single-run loop |")
    out("|---|---|---|")
    out(f"| single run (Simulation) | {single:.2f} | 1.0x |")
    for B in (1, 16, 256, 1024):
        configs = [
            dataclasses.replace(base, smc=SmcGains(rho=0.1 + 0.9 * i / max(1, B - 1))) for i in range(B)
        ]
        batch = BatchSimulation(configs, model, ref)
        for _ in range(1000):
            batch.step()
        start = time.perf_counter()
        for _ in range(args.steps):
            batch.step()
        per = (time.perf_counter() - start) / (args.steps * B) * 1e6
        out(f"| {B} | {per:.2f} | {single / per:.1f}x |")
    out.save(args.markdown)


if __name__ == "__main__":
    main()
