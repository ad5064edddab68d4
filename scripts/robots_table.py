"""Write the docs' table of arms: the letter's comparison on every named robot, 10 s at dt = 1 ms.

    .venv/bin/python scripts/robots_table.py          # writes docs/figures/arms.md

Nothing in it is timing (bench/bench_joints.py measures the cost per step), so the same code gives
the same table on one machine; tests/test_robots.py recomputes each arm's row from its own runs and
fails when the committed table differs by more than its TOLERANCE.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

from smc_core import run_controllers
from smc_core.robots import ROBOTS, RobotSpec, load_model, robot_config

OUT = Path(__file__).resolve().parents[1] / "docs" / "figures" / "arms.md"
HEADER = (
    "| robot | joints | κ | SMC RMS error [rad] | USOSMO-SMC RMS error [rad] | error ratio "
    "| SMC torque var. [N m/s] | USOSMO-SMC torque var. [N m/s] |\n|---|---|---|---|---|---|---|---|\n"
)
DURATION = 10.0
"""Each arm's run [s]."""
TOLERANCE = 0.02
"""How far an arm's measured numbers may be from the committed table in tests/test_robots.py
(relative; its label exactly): the runs' last bits differ between CPUs and the chattering
amplifies them. Measured on six CPUs' roundings (this machine's OpenBLAS kernels and others chosen
with OPENBLAS_CORETYPE): every number within 0.8 %, but the USOSMO-SMC columns of the two arms at
κ = 8, which docs/arms.md states: the Panda's error 1.48·10⁻⁴ to 1.75·10⁻⁴ rad (15 %), the Z1's
2.12·10⁻⁴ to 2.33·10⁻⁴ (10 %), the error ratios with them, their torque variation within 2.3 %."""
WIDER = {arm: {4: 0.3, 5: 0.3, 7: 0.05} for arm in ("panda", "z1")}
"""The cells of an arm's row that vary more (by their place in it, the label's 0): the
USOSMO-SMC's error, the error ratio and the USOSMO-SMC's torque variation."""


def row(spec: RobotSpec, n: int, metrics: dict[str, dict]) -> str:
    """One arm's row from its runs' metrics (by controller), the largest joint value shown."""
    e_smc, e_obs = max(metrics["smc"]["rms_error_joint"]), max(metrics["usosmo"]["rms_error_joint"])
    tv_smc, tv_obs = max(metrics["smc"]["torque_tv_per_s"]), max(metrics["usosmo"]["torque_tv_per_s"])
    return (
        f"| {spec.name}: {spec.title} | {n} | {spec.kappa:g} | {e_smc:.2e} | {e_obs:.2e} "
        f"| {e_smc / e_obs:.0f}× | {tv_smc:.3g} | {tv_obs:.3g} |\n"
    )


def main() -> None:
    rows = []
    for spec in ROBOTS.values():
        model = load_model(spec)
        config = dataclasses.replace(robot_config(spec, model), duration=DURATION)
        rows.append(row(spec, model.n, {r.name: r.metrics for r in run_controllers(config, model=model)}))
        print(rows[-1], end="", file=sys.stderr)
    OUT.write_text(HEADER + "".join(rows))


if __name__ == "__main__":
    main()
