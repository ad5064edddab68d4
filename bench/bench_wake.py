"""Benchmark: what a control step costs when the steps come in batches, one batch per wake.

    .venv/bin/python bench/bench_wake.py [--seconds 3] [--markdown docs/bench/wake.md]

A live run at 1x sleeps between batches of steps: each wake takes the steps due since the last.
This steps the default arm's two controllers (compare mode, dt = 1 ms) in batches of the steps
due after 5, 10, 20, 33, 50 and 100 ms of sleep, for `--seconds` each, and then in one long batch, and
reports the simulation thread's CPU time per control step taken in the batches (time.thread_time).
The steps after a wake are dearer than those of a long batch, so the live run wakes once per
publication (20 times a second in the dashboard; `smc_core.live.run`). Two more rows spend the 50 ms
between batches awake instead: in a busy wait, and in work that writes 8 MB of memory (which empties
the caches): they tell a core that is slow after it slept from caches that are cold.
"""

from __future__ import annotations

import argparse
import time

from default_run import default_run, simulations  # (bench/default_run.py)
from report import Report, markdown_option  # (bench/report.py)

from smc_core.simulation import Simulation

out = Report()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=3.0, help="wall time per batch size [s]")
    markdown_option(ap)
    args = ap.parse_args()

    settings, model, ref = default_run()
    cfg = settings.config

    def sims() -> list[Simulation]:
        return simulations(settings, model, ref)

    for sim in sims():
        sim.advance(100)  # (numba's machine code loaded)
    out("# A control step's CPU when the steps come in batches (2 controllers, dt = 1 ms, 1x)\n")
    out(
        "| sleep between batches [ms] | steps per batch and controller | CPU per step [us] "
        "| share of a core at 1x |"
    )
    out("|---|---|---|---|")

    def batches(per: int, wait) -> float:
        """CPU per step in batches of `per` steps per controller, `wait()` between batches [s]."""
        run, steps, cpu = sims(), 0, 0.0
        wall0 = time.perf_counter()
        while time.perf_counter() - wall0 < args.seconds and run[0].k + per <= cfg.steps:
            start = time.thread_time()
            for sim in run:
                sim.advance(per)
            cpu += time.thread_time() - start
            steps += per * len(run)
            wait()
        return cpu / steps

    controllers = len(sims())

    def row(label: str, per: int, cost: float) -> None:
        out(f"| {label} | {per} | {1e6 * cost:.1f} | {100 * cost * controllers / cfg.dt:.1f} % |")

    for ms in (5, 10, 20, 33, 50, 100):
        per = max(1, round(ms * 1e-3 / cfg.dt))
        row(str(ms), per, batches(per, lambda ms=ms: time.sleep(ms * 1e-3)))
    per = round(0.05 / cfg.dt)
    row("none: 50 ms of busy wait instead", per, batches(per, lambda: _busy(0.05)))
    row("none: 50 ms of writing 8 MB instead", per, batches(per, lambda: _sweep(0.05)))
    run = sims()
    cpu0 = time.thread_time()
    for sim in run:
        sim.advance(5000)
    cost = (time.thread_time() - cpu0) / (5000 * len(run))
    out(f"| none (one batch) | 5000 | {1e6 * cost:.1f} | {100 * cost * len(run) / cfg.dt:.1f} % |")
    out.save(args.markdown)


def _busy(seconds: float) -> None:
    """Wait awake: the core does not sleep."""
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        pass


_MEMORY = bytearray(8 << 20)


def _sweep(seconds: float) -> None:
    """Work awake that writes 8 MB of memory again and again (more than the caches hold)."""
    end, k = time.perf_counter() + seconds, 0
    while time.perf_counter() < end:
        k = (k + 1) % 251
        _MEMORY[:] = bytes([k]) * len(_MEMORY)


if __name__ == "__main__":
    main()
