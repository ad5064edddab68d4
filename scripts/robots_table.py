"""Print the README's table of arms: the letter's comparison on every named robot, 10 s at dt = 1 ms.

.venv/bin/python scripts/robots_table.py
"""

from __future__ import annotations

import dataclasses

from smc_core import run_controllers
from smc_core.robots import ROBOTS, load_model, robot_config


def main() -> None:
    print(
        "| robot | joints | κ | SMC RMS error [rad] | USOSMO-SMC RMS error [rad] | error ratio "
        "| SMC torque var. [N m/s] | USOSMO-SMC torque var. [N m/s] | µs/step |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for spec in ROBOTS.values():
        model = load_model(spec)
        config = dataclasses.replace(robot_config(spec, model), duration=10.0)
        runs = {r.name: r.metrics for r in run_controllers(config, model=model)}
        e_smc, e_obs = max(runs["smc"]["rms_error_joint"]), max(runs["usosmo"]["rms_error_joint"])
        tv_smc, tv_obs = max(runs["smc"]["torque_tv_per_s"]), max(runs["usosmo"]["torque_tv_per_s"])
        us = 1e6 * runs["usosmo"]["wall_time_s"] / runs["usosmo"]["steps"]
        print(
            f"| {spec.name}: {spec.title} | {model.n} | {spec.kappa:g} | {e_smc:.2e} | {e_obs:.2e} "
            f"| {e_smc / e_obs:.0f}× | {tv_smc:.3g} | {tv_obs:.3g} | {us:.0f} |"
        )


if __name__ == "__main__":
    main()
