"""Benchmark: how soon the dashboard's Landscape and Tune tabs show something, and the live run meanwhile.

    .venv/bin/python bench/bench_landscape.py [--markdown FILE]

Starts the dashboard (the letter's run playing at 1x), then, from the tabs' default widgets, the
Landscape's 6 x 6 map and the Tune tab's search, one after the other, as a click on their Run
buttons does: the time to the first picture (the coarse map; the fronts after the first
generation), to the end, and the live run's real-time factor over that time.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

from report import Report, markdown_option  # (bench/report.py)

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # (the dashboard is the folder app/)
out = Report()


def _measure(dash, job) -> tuple[float, float, float]:
    """(s to the first picture, s to the end, the live run's RTF meanwhile)."""
    t_sim0, t0 = dash.live.snapshot().t, time.monotonic()
    assert job.start()
    first = None
    while job._jobs.running:
        if first is None and job.image.visible:
            first = time.monotonic() - t0
        time.sleep(0.01)
    wall = time.monotonic() - t0
    return first if first is not None else wall, wall, (dash.live.snapshot().t - t_sim0) / wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    markdown_option(ap)
    args = ap.parse_args()
    from app.dashboard import Dashboard

    dash = Dashboard(port=0, verbose=False, playing=True)
    try:
        while dash.live.snapshot() is None or dash.live.snapshot().t < 2.0:
            time.sleep(0.05)
        view = dash.view
        out(f"# The tabs' background jobs ({platform.machine()}, {os.cpu_count()} cores), from a click\n")
        out("| job | first picture [s] | done [s] | live run meanwhile |")
        out("|---|---|---|---|")
        ls = view.landscape
        first, wall, rtf = _measure(dash, ls)
        n = int(ls.x_n.value) * int(ls.y_n.value)
        out(f"| Landscape: {n} variants of {ls.duration.value:g} s (coarse 3 × 3 map first) | "
            f"{first:.1f} | {wall:.1f} | {rtf:.2f}× real time |")  # fmt: skip
        tune = view.tune
        first, wall, rtf = _measure(dash, tune)
        out(f"| Tune: {int(tune.budget.value)} candidates of {tune.duration.value:g} s (fronts after each "
            f"generation) | {first:.1f} | {wall:.1f} | {rtf:.2f}× real time |")  # fmt: skip
    finally:
        dash.close()
    out.save(args.markdown)


if __name__ == "__main__":
    main()
