"""Benchmark: what a page's drag-zoom detail costs the server (app/charts/zoom.py).

    .venv/bin/python bench/bench_zoom.py [--repeat 50]

Runs the letter's two controllers for 6 s at 1 ms, then for zoomed ranges of 20 ms, 0.2 s, 2 s and
5 s builds what one redraw of a zoomed page's torque detail builds (each controller's detail
window, then the chart's data tuple) and reports the CPU time per redraw and the bytes of data it
sends that page. A zoomed page is redrawn at the plots' rate (6 Hz) while the run plays, once
while it is paused.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from report import Report, markdown_option  # (bench/report.py)
from smc_lab.charts.styles import _data
from smc_lab.charts.zoom import DETAIL_POINTS

from smc_core import RobotModel, SimConfig
from smc_core.live.windows import detail_window
from smc_core.simulation import Simulation

out = Report()

PLOT_HZ = 6.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=50)
    markdown_option(ap)
    args = ap.parse_args()
    model = RobotModel()
    logs = []
    for name in ("smc", "usosmo"):
        sim = Simulation(SimConfig(duration=6.0, dt=1e-3, controller=name), model)
        sim.advance(6000)
        logs.append(sim.log)
    out("| zoomed range | rows per controller | CPU per redraw [ms] | bytes per redraw | KiB/s at 6 Hz |")
    out("|---|---|---|---|---|")
    for span in (0.02, 0.2, 2.0, 5.0):
        t0, t1 = 5.9 - span, 5.9
        start = time.perf_counter()
        for _ in range(args.repeat):
            windows = [detail_window(log, t0, t1, 1e-3, DETAIL_POINTS) for log in logs]
            decimated = any(int(w["stride"]) > 1 for w in windows)
            signals = [
                (w["tau"][:, j], w["tau_lo"][:, j], w["tau_hi"][:, j])
                for w in windows
                for j in range(model.n)
            ]
            data = _data(windows[0]["t"], signals, decimated, stairs=True)
        cpu = (time.perf_counter() - start) / args.repeat
        size = sum(np.asarray(x).nbytes for x in data)
        rows = len(windows[0]["t"])
        out(f"| {span:g} s | {rows} | {cpu * 1e3:.2f} | {size:,} | {size * PLOT_HZ / 1024:.0f} |")
    out.save(args.markdown)


if __name__ == "__main__":
    main()
