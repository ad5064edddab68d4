"""Benchmark: the live run's real-time factor and the server's memory while two pages take Export
PNG and Record back to back (the tester's watchers stalled the run to 0.02-0.37x).

    .venv/bin/python bench/bench_exports.py [SECONDS] [png|record|both|open]

Serves the default dashboard in this process, lets it run 3 s, then two threads call what Export
PNG (`Dashboard.plot_png`) and Record (`app.bundle.bundle`) call, one after the other for SECONDS
(30 by default; `both`, the default, alternates them) while the run's measured real-time factor is
sampled each second; prints how many files were built, the lowest, 10th-percentile and median
real-time factor, and the server's RSS before and after. `open` reads the largest recording the
dashboard opens (three 200 000-step logs: `smc-sim run --duration 20 --dt 0.0001`, zipped) as
Open recording does, without opening it (as another page's upload would while this run plays).
"""

from __future__ import annotations

import sys
import threading
import time
import traceback

from app.bundle import bundle
from app.dashboard import Dashboard
from app.recordings import Recordings


def largest_recording() -> bytes:
    """Record's zip of the longest run the dashboard opens, all three controllers."""
    import io
    import subprocess
    import tempfile
    import zipfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        args = ["run", "--duration", "20", "--dt", "0.0001", "--controller", "all", "--out", str(out)]
        subprocess.run([sys.executable, "-m", "smc_core.cli", *args], check=True, capture_output=True)
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
            for path in sorted(out.iterdir()):
                z.write(path, path.name)
        return buf.getvalue()


def rss_mb() -> int:
    """This process's resident memory [MB] (Linux)."""
    with open("/proc/self/status") as f:
        line = next(x for x in f if x.startswith("VmRSS"))
    return int(line.split()[1]) // 1024


def main() -> None:
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 30.0
    what = sys.argv[2] if len(sys.argv) > 2 else "both"
    dash = Dashboard(port=0, verbose=False)
    builds = {"png": [dash.view.downloads.plot_png], "record": [lambda: bundle(dash.view)]}
    builds["both"] = builds["png"] + builds["record"]
    if what == "open":
        big = largest_recording()
        builds["open"] = [lambda: Recordings.read(big, "largest.zip")]
    try:
        while dash.live.snapshot() is None or dash.live.snapshot().t < 3:
            time.sleep(0.1)
        stop = time.monotonic() + seconds
        count = [0]

        def export(turn: int) -> None:
            while time.monotonic() < stop:
                try:
                    builds[what][turn % len(builds[what])]()
                except Exception:
                    traceback.print_exc()
                    return
                count[0] += 1
                turn += 1

        before = rss_mb()
        threads = [threading.Thread(target=export, args=(i,)) for i in range(2)]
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
            f"{count[0]} files ({what}) in {seconds:g} s; real-time factor each second: "
            f"min {samples[0]:.2f}, "
            f"10th percentile {samples[len(samples) // 10]:.2f}, median {samples[len(samples) // 2]:.2f}; "
            f"server RSS {before} -> {rss_mb()} MB"
        )
    finally:
        dash.close()


if __name__ == "__main__":
    main()
