"""Benchmark: cost of one control step against the number of joints (3, 6, 7).

    .venv/bin/python bench/bench_joints.py [--steps 5000] [--markdown docs/bench/joints.md]

Times Simulation.advance on the letter's arm (3 joints), the UR5 (6) and the Panda (7), USOSMO-SMC,
best of three, after the reference is built (the reference's IK cost is reported apart).
"""

from __future__ import annotations

import argparse
import dataclasses
import time

from report import Report, markdown_option  # (bench/report.py)

from smc_core import Simulation, make_reference
from smc_core.robots import get, load_model, robot_config


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=5000, help="control steps per timing (default: 5000)")
    markdown_option(ap)
    args = ap.parse_args()
    out = Report()
    out("| robot | joints | µs per step | IK reference [µs per sample] |")
    out("|---|---|---|---|")
    for name in ("arm3", "ur5", "panda"):
        spec = get(name)
        model = load_model(spec)
        config = dataclasses.replace(robot_config(spec, model), duration=args.steps * 1e-3)
        start = time.perf_counter()
        ref = make_reference(model, config)
        ik = (time.perf_counter() - start) / len(ref.t) * 1e6
        best = float("inf")
        for _ in range(3):
            sim = Simulation(config, model, ref)
            start = time.perf_counter()
            sim.advance(args.steps)
            best = min(best, time.perf_counter() - start)
        out(f"| {name} | {model.n} | {best / args.steps * 1e6:.1f} | {ik:.0f} |")
    out.save(args.markdown)


if __name__ == "__main__":
    main()
