"""Benchmark: what one page's flood of drag-zooms costs another page's run (app/charts/zoom.py).

    .venv/bin/python bench/bench_zoom_flood.py [--seconds 20] [--rate 50] [--classroom]

Serves the dashboard (default run, playing at 1x) on loopback in this process, and from a second
process opens two pages that speak viser's protocol: one only watches, the other sends its hidden
zoom box (`smc-zoom`, as the page script does) `--rate` zooms a second for `--seconds` s, each
"<chart> t0 t0+24.9" over the whole run, cycling the six charts (δ, |δ − δ̂|, τ, |e|, |s|, τ_ext:
each a chart switch, the costliest zoom). Every 2 s it reports the shared run's real-time factor
(as bench_dashboard.py measures it), the one the run itself reports (its snapshots' `rtf`, which
the page shows: the median of the window's reads, as it reads 0 for a moment at each start-over),
the server's CPU (all its threads, as a share of one core) and how many zoom details the server
computed (calls of the run's `detail_windows`), for 4 s before the flood, during it and 4 s after.
"""

from __future__ import annotations

import argparse
import asyncio
import multiprocessing as mp
import resource
import statistics
import time

from bench_dashboard import SimClock, text_box  # (bench/bench_dashboard.py)
from report import Report, markdown_option  # (bench/report.py)

out = Report()

CHARTS = ("tau", "s", "error", "delta", "estimate", "tau_ext")
"""The charts the flood cycles through (each zoom asks for another one)."""
SAMPLE = 2.0
"""Each sample's window [s]."""
CALM = 4.0
"""The windows before and after the flood [s]."""


def _pages_main(url: str, begin: float, seconds: float, rate: float, result) -> None:
    """Runs in a separate process: a watching page, and a page that floods its zoom box from
    `begin` (time.time()) for `seconds` s; sends back how many zooms went out."""
    import msgspec
    import viser
    import websockets
    import zstandard
    from smc_lab.server.page_script import ZOOM_LABEL
    from viser import _messages

    camera = _messages.ViewerCameraMessage(
        (1.0, 0.0, 0.0, 0.0), (3.0, -2.0, 1.7), 1.0, 0.01, 100.0, 1000, 1600, (0.3, -0.6, 0.7), (0, 0, 1)
    )

    def zoom_box(raw: bytes, dctx) -> str | None:
        return text_box(raw, dctx, ZOOM_LABEL)

    async def page(stop: float, flood: tuple[float, float] | None, sent: list[int]) -> None:
        async with websockets.connect(
            url, subprotocols=[f"viser-v{viser.__version__}"], max_size=None, compression=None
        ) as ws:
            await ws.send(msgspec.msgpack.encode(camera.as_serializable_dict()))
            box: list[str] = []

            async def read() -> None:  # (a page reads all it is sent, as a browser does)
                dctx = zstandard.ZstdDecompressor()
                while time.time() < stop:
                    try:
                        raw = await asyncio.wait_for(ws.recv(), timeout=1.0)
                    except asyncio.TimeoutError:
                        continue
                    if flood is not None and not box and isinstance(raw, bytes):
                        found = zoom_box(raw, dctx)
                        if found is not None:
                            box.append(found)

            reader = asyncio.create_task(read())
            if flood is not None:
                begin, end = flood
                await asyncio.sleep(max(0.0, begin - time.time()))
                i, period = 0, 1.0 / rate
                while time.time() < end and box:  # (bounded: until the flood's end)
                    t0 = 0.01 * (i % 7)
                    text = f"{CHARTS[i % len(CHARTS)]} {t0:.6f} {t0 + 24.9:.6f}"
                    update = _messages.GuiUpdateMessage(box[0], {"value": text})
                    await ws.send(msgspec.msgpack.encode(update.as_serializable_dict()))
                    i += 1
                    sent[0] += 1
                    await asyncio.sleep(max(0.0, begin + i * period - time.time()))
                if box:  # zoomed out at the end, as a double-click does
                    await ws.send(msgspec.msgpack.encode(
                        _messages.GuiUpdateMessage(box[0], {"value": ""}).as_serializable_dict()
                    ))  # fmt: skip
            await reader

    async def main() -> None:
        end = begin + seconds
        stop = end + CALM + 2.0
        sent = [0]
        await asyncio.gather(page(stop, None, sent), page(stop, (begin, end), sent))
        result.send(sent[0])

    asyncio.run(main())


def _cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def _sample(live, counted: list[int]) -> tuple[float, float, float, int]:
    """One window of SAMPLE s: (real-time factor, the run's own median, server CPU, zooms computed)."""
    clock, cpu0, calls0, wall0 = SimClock(live.snapshot()), _cpu(), counted[0], time.perf_counter()
    shown = []  # the run's own figure at each read (the page's "real time" text)
    while time.perf_counter() - wall0 < SAMPLE:
        time.sleep(0.05)
        snap = live.snapshot()
        clock.read(snap)
        shown.append(snap.rtf)
    wall = time.perf_counter() - wall0
    return clock.rtf, statistics.median(shown), (_cpu() - cpu0) / wall, counted[0] - calls0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=20.0, help="how long the flood lasts [s] (at most 60)")
    ap.add_argument("--rate", type=float, default=50.0, help="zooms a second the flooding page sends")
    ap.add_argument("--classroom", action="store_true", help="serve classroom roles: both pages watch")
    markdown_option(ap)
    args = ap.parse_args()
    seconds = min(max(args.seconds, SAMPLE), 60.0)
    rate = min(max(args.rate, 1.0), 200.0)

    from smc_lab.dashboard import Dashboard

    dash = Dashboard(host="127.0.0.1", port=0, verbose=False, classroom=args.classroom, local_drives=False)
    try:
        live = dash.live
        while live.snapshot() is None or live.snapshot().status != "running":
            time.sleep(0.1)
        time.sleep(2.0)
        counted = [0]
        run = dash.view.zooms._live  # (the run the zoom details are read from)
        detail_windows = run.detail_windows

        def counting(*a, **k):
            counted[0] += 1
            return detail_windows(*a, **k)

        run.detail_windows = counting
        # The flood begins once the pages' process has started and its pages have their panels,
        # and CALM s of the windows before it have been sampled.
        begin = time.time() + CALM + 4.0
        parent, child = mp.Pipe()
        url = f"ws://127.0.0.1:{dash.server.get_port()}"
        proc = mp.get_context("spawn").Process(target=_pages_main, args=(url, begin, seconds, rate, child))
        proc.start()
        time.sleep(max(0.0, begin - CALM - time.time()))
        rows = []
        phases = [("before", CALM)] + [("flood", SAMPLE)] * int(seconds // SAMPLE) + [("after", CALM)]
        for phase, span in phases:
            for _ in range(int(span // SAMPLE)):
                sample = _sample(live, counted)
                rows.append((phase, time.time() - begin, *sample))
        sent = parent.recv() if parent.poll(CALM + 10.0) else 0
        proc.join(30.0)
    finally:
        dash.close()
    who = "two watchers (--classroom)" if args.classroom else "two loopback pages"
    out(f"# One page floods its zoom box, {rate:g} zooms/s for {seconds:g} s ({sent} sent), cycling "
        f"{len(CHARTS)} charts; {who}; the shared run's real-time factor every {SAMPLE:g} s\n")  # fmt: skip
    out("| phase | t [s] from the flood's start | real-time factor | the run's own (median read) "
        "| server CPU [% of one core] | zooms computed |")  # fmt: skip
    out("|---|---|---|---|---|---|")
    for phase, t, rtf, shown, cpu, calls in rows:
        out(f"| {phase} | {t:.0f} | {rtf:.2f} | {shown:.2f} | {100 * cpu:.0f} | {calls} |")
    flood = [r for r in rows if r[0] == "flood"]
    if flood:
        rtf, own, cpu = ([r[i] for r in flood] for i in (2, 3, 4))
        out(f"\nDuring the flood: real-time factor min {min(rtf):.2f}, median {statistics.median(rtf):.2f} "
            f"(the run's own, lowest window {min(own):.2f}); server CPU median "
            f"{100 * statistics.median(cpu):.0f} %; {sum(r[5] for r in flood)} zoom details computed for "
            f"{sent} zooms sent.")  # fmt: skip
    out.save(args.markdown)


if __name__ == "__main__":
    main()
