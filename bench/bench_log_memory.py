"""Benchmark: what a live run's logs hold in memory, a controller's 20 s at dt = 1 ms and 0.1 ms,
and the whole process with all three controllers and a pinned run at 0.1 ms.

    .venv/bin/python bench/bench_log_memory.py [--markdown docs/bench/log-memory.md]

For each dt, `tracemalloc` measures one controller's 20 s simulation: its log (what the dashboard
keeps per controller for the timeline), and the whole simulation at its peak (reference and
waves included). Then a LiveRun of all three controllers at 0.1 ms runs its 20 s, is pinned, and
runs 20 s more; the process's RSS is read at each stage.
"""

from __future__ import annotations

import argparse
import time
import tracemalloc

from report import Report, markdown_option  # (bench/report.py)

from smc_core import SimConfig, Simulation, make_reference, robots
from smc_core.live import LiveRun, LiveSettings, Pin, Play, Reset

MB = 1e6


def rss_mb() -> float:
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmRSS")) / 1e3


def one_log(model, dt: float) -> tuple[int, float, float]:
    """(floats per step, the log's MB, the simulation's peak MB) of one controller's 20 s run,
    traced after numba's start-up (whose own allocations are not the run's)."""
    config = SimConfig(dt=dt)
    tracemalloc.start()
    ref = make_reference(model, config)
    log = Simulation(config, model, ref).run()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return log.width, len(log) * log.width * 8 / MB, peak / MB


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    markdown_option(p)
    args = p.parse_args()
    _, model = robots.resolve("arm3")
    Simulation(SimConfig(duration=0.01), model).run()  # numba's start-up, before anything is traced
    out = Report()
    out("| one controller, 20 s | floats per step | its log [MB] | whole simulation, peak [MB] |")
    out("|---|---|---|---|")
    for dt in (1e-3, 1e-4):
        floats, log_mb, peak = one_log(model, dt)
        out(f"| dt = {dt * 1e3:g} ms | {floats} | {log_mb:.1f} | {peak:.0f} |")
    out("")
    out("| live run, all three controllers at dt = 0.1 ms | process RSS [MB] |")
    out("|---|---|")
    out(f"| before it starts | {rss_mb():.0f} |")
    settings = LiveSettings(mode="all", config=SimConfig(dt=1e-4), speed=float("inf"), loop=False)
    run = LiveRun(settings, model.copy(), playing=False).start()

    def until(condition, what: str) -> None:
        deadline = time.monotonic() + 600
        while time.monotonic() < deadline:
            snap = run.snapshot()
            if snap is not None and condition(snap):
                return
            time.sleep(0.2)
        raise SystemExit(f"the live run: no {what} in 10 minutes")

    try:
        until(lambda s: s.status == "paused", "start")
        run.submit(Play())
        until(lambda s: s.status == "finished", "end")
        out(f"| its 20 s run | {rss_mb():.0f} |")
        run.submit(Pin())
        until(lambda s: s.pinned_at is not None, "pin")
        run.submit(Reset())
        until(lambda s: s.status != "finished", "reset")
        run.submit(Play())
        until(lambda s: s.status == "finished" and s.pinned_at is not None, "second end")
        out(f"| pinned, and 20 s more | {rss_mb():.0f} |")
    finally:
        run.stop()
    out.save(args.markdown)


if __name__ == "__main__":
    main()
