"""Benchmark: the live run's real-time factor and the server's memory while two pages take Export
PNG back to back (the tester's watchers stalled the run to 0.02-0.37x).

    .venv/bin/python bench/bench_exports.py [SECONDS]

Serves the default dashboard in this process, lets it run 3 s, then two threads call what Export
PNG calls (`Dashboard.plot_png`) one after the other for SECONDS (30 by default) while the run's
measured real-time factor is sampled each second; prints how many PNGs were drawn, the lowest,
10th-percentile and median real-time factor, and the server's RSS before and after.
"""

from __future__ import annotations

import sys
import threading
import time
import traceback

from app.dashboard import Dashboard


def rss_mb() -> int:
    """This process's resident memory [MB] (Linux)."""
    with open("/proc/self/status") as f:
        line = next(x for x in f if x.startswith("VmRSS"))
    return int(line.split()[1]) // 1024


def main() -> None:
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 30.0
    dash = Dashboard(port=0, verbose=False)
    try:
        while dash.live.snapshot() is None or dash.live.snapshot().t < 3:
            time.sleep(0.1)
        stop = time.monotonic() + seconds
        count = [0]

        def export() -> None:
            while time.monotonic() < stop:
                try:
                    dash.plot_png()
                except Exception:
                    traceback.print_exc()
                    return
                count[0] += 1

        before = rss_mb()
        threads = [threading.Thread(target=export) for _ in range(2)]
        for thread in threads:
            thread.start()
        samples = []
        while time.monotonic() < stop:
            time.sleep(1.0)
            samples.append(dash.live.snapshot().rtf)
        for thread in threads:
            thread.join()
        samples.sort()
        print(
            f"{count[0]} PNGs in {seconds:g} s; real-time factor each second: min {samples[0]:.2f}, "
            f"10th percentile {samples[len(samples) // 10]:.2f}, median {samples[len(samples) // 2]:.2f}; "
            f"server RSS {before} -> {rss_mb()} MB"
        )
    finally:
        dash.close()


if __name__ == "__main__":
    main()
