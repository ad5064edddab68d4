"""Benchmark: the live run's real-time factor and the server's memory while two pages take Export
PNG and Record back to back (the tester's watchers stalled the run to 0.02-0.37x).

    .venv/bin/python bench/bench_exports.py [SECONDS] [png,record,both,open] [--markdown FILE]

Serves the default dashboard in this process, lets it run 3 s, then two threads call what Export
PNG (`Dashboard.plot_png`) and Record (`app.files.record.bundle`) call, one after the other for SECONDS
(30 by default; `both`, the default, alternates them) while the run's measured real-time factor is
sampled each second; prints how many files were built, the lowest, 10th-percentile and median
real-time factor, and the server's RSS before and after, one row per mode (`--markdown FILE` writes
the table there too: the docs include docs/bench/exports.md). `open` reads the largest recording the
dashboard opens (three 200 000-step logs: `smc-sim run --duration 20 --dt 0.0001`, zipped) as
Open recording does, without opening it (as another page's upload would while this run plays).
"""

from __future__ import annotations

import argparse
import sys
import threading
import time
import traceback
from pathlib import Path

from report import print_and_write
from smc_lab.dashboard import Dashboard
from smc_lab.files.record import bundle
from smc_lab.files.recordings import Recordings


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


def measure(dash: Dashboard, what: str, build, seconds: float) -> str:
    """Two threads call `build` back to back for `seconds`; one table row of what the run held."""
    stop = time.monotonic() + seconds
    count = [0]

    def export() -> None:
        while time.monotonic() < stop:
            try:
                build()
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
    low, tenth, median = samples[0], samples[len(samples) // 10], samples[len(samples) // 2]
    return f"| {what} | {count[0]} | {low:.2f} | {tenth:.2f} | {median:.2f} | {before} → {rss_mb()} |"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("seconds", nargs="?", type=float, default=30.0)
    ap.add_argument("what", nargs="?", default="png,record,both,open", help="comma-separated modes")
    ap.add_argument("--markdown", type=Path, default=None, help="also write the table there")
    args = ap.parse_args()
    dash = Dashboard(port=0, verbose=False)
    view = dash.view
    assert view is not None
    png, record = view.downloads.plot_png, (lambda: bundle(view))
    both = iter(())

    def alternate() -> bytes:
        nonlocal both
        step = next(both, None)
        if step is None:
            both = iter((png, record))
            step = next(both)
        return step()

    builds = {"png": png, "record": record, "both": alternate}
    modes = args.what.split(",")
    if "open" in modes:
        big = largest_recording()
        builds["open"] = lambda: Recordings.read(big, "largest.zip")
    out = [
        f"| {args.seconds:g} s, two pages | files | RTF min | RTF 10th pct. | RTF median | server RSS [MB] |",
        "|---|---|---|---|---|---|",
    ]
    try:
        while dash.live.snapshot() is None or dash.live.snapshot().t < 3:
            time.sleep(0.1)
        for what in modes:
            out.append(measure(dash, what, builds[what], args.seconds))
            print(out[-1], flush=True)
    finally:
        dash.close()
    print_and_write(out, args.markdown)


if __name__ == "__main__":
    main()
