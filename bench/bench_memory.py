"""Benchmark: what the dashboard's server holds in memory, per arm and per page.

    .venv/bin/python bench/bench_memory.py [--pages 10] [--settle 8] [--markdown FILE]

Starts `python -m app` in a process of its own and drives it over viser's protocol (as
`bench_soak.py` does). It prints the server's RSS with one page, after each arm is loaded once
through the Robot menu (each stays loaded: a model, its reference and its meshes), back on the
default arm, with `--pages` more reading pages, and after they leave. `--markdown FILE` also
writes the table there (the docs include docs/bench/memory.md).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_soak import Page, _proc, serve
from report import markdown_option, print_and_write

from smc_core import robots


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pages", type=int, default=10)
    ap.add_argument("--settle", type=float, default=8.0, help="seconds to wait before each reading")
    markdown_option(ap)
    args = ap.parse_args()
    server, url = serve()
    rows: list[tuple[str, int]] = []

    def settle(pages: list[Page]) -> int:
        end = time.monotonic() + args.settle
        while time.monotonic() < end:
            for page in pages:
                page.pump()
            time.sleep(0.2)
        return _proc(server.pid)[0]

    try:
        page = Page.connect(url)
        page.wait_for(lambda: "Robot" in page.widgets)
        rows.append(("one page, the default arm", settle([page])))
        arms = [name for name in robots.ROBOTS if name != "arm3"]
        for name in arms:
            page.choose("Robot", name)
            rows.append((f"+ {name} loaded", settle([page])))
        page.choose("Robot", "arm3")
        rows.append(("back on the default arm", settle([page])))
        guests = [Page(url) for _ in range(args.pages)]
        rows.append((f"+ {args.pages} reading pages", settle([page, *guests])))
        for guest in guests:
            guest.close()
        rows.append(("after they left", settle([page])))
        page.close()
    finally:
        server.terminate()
        server.wait(30)
    out = ["| state | server RSS [MB] | change [MB] |", "|---|---|---|"]
    last = rows[0][1]
    for label, rss in rows:
        out.append(f"| {label} | {rss} | {rss - last:+d} |")
        last = rss
    print_and_write(out, args.markdown)


if __name__ == "__main__":
    main()
