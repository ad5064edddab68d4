"""Benchmark: what a live run's publication costs its simulation thread, pass by pass.

    .venv/bin/python bench/bench_windows.py [--seconds 20] [--markdown docs/bench/windows.md]

Steps the default arm's two controllers (compare mode, dt = 1 ms) for `--seconds` and, as the live
run does at 1x while a page watches (every 200 control steps: 5 times a second), builds each
controller's plot window (5 s, 128 buckets) and phase-plane trail (5 s, 90 states), and the live
metrics (3 s) once a second. Reports the CPU time of each per pass, median over the run (the log grows
all along, so every pass meets a longer log, and the open rows the log has not packed yet grow from
0 to 4096 and back).
"""

from __future__ import annotations

import argparse
import statistics
import time

from default_run import default_run, simulations  # (bench/default_run.py)
from report import Report, markdown_option  # (bench/report.py)
from smc_lab.text.panels import METRICS_WINDOW

from smc_core.live.run import PHASE_POINTS
from smc_core.live.windows import PlotWindows, phase_trail, window_metrics

out = Report()

PASS_STEPS = 200
"""Control steps between two plot passes at 1x (5 Hz at 1 ms)."""
POINTS = 128
"""Buckets of a plot window (the live run's)."""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=20.0, help="simulated time [s]")
    markdown_option(ap)
    args = ap.parse_args()

    settings, model, ref = default_run()
    cfg = settings.config
    sims = simulations(settings, model, ref)
    windows = PlotWindows(POINTS)
    seconds = settings.plot_window
    times: dict[str, list[float]] = {"plot window": [], "phase trail": [], "live metrics": []}
    steps = min(round(args.seconds / cfg.dt), cfg.steps)
    for k in range(PASS_STEPS, steps + 1, PASS_STEPS):
        for sim in sims:
            sim.advance(PASS_STEPS)
        for sim in sims:
            name = sim.config.controller
            t0 = time.thread_time()
            windows.window(name, sim.log, seconds, cfg.dt)
            t1 = time.thread_time()
            phase_trail(sim.log, sim.reference.v, cfg.dt, seconds, PHASE_POINTS)
            t2 = time.thread_time()
            times["plot window"].append(t1 - t0)
            times["phase trail"].append(t2 - t1)
            if k % (5 * PASS_STEPS) == 0:
                t3 = time.thread_time()
                window_metrics(sim.log, METRICS_WINDOW, cfg.dt)
                times["live metrics"].append(time.thread_time() - t3)
    out(
        f"# A live run's publication, per controller and pass ({args.seconds:g} s at dt = 1 ms, "
        "compare mode)\n"
    )
    out(
        "| part | passes per second at 1x | CPU per pass [us], median | max [us] "
        "| share of a core, 2 controllers |"
    )
    out("|---|---|---|---|---|")
    rates = {"plot window": 5.0, "phase trail": 5.0, "live metrics": 1.0}
    for part, values in times.items():
        med = statistics.median(values)
        share = 100 * 2 * rates[part] * med
        out(f"| {part} | {rates[part]:g} | {1e6 * med:.0f} | {1e6 * max(values):.0f} | {share:.2f} % |")
    out.save(args.markdown)


if __name__ == "__main__":
    main()
