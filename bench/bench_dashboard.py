"""Benchmark: the dashboard under load, and the latency from a slider to the plots.

    .venv/bin/python bench/bench_dashboard.py [--seconds 10] [--clients 1,5,20] [--classroom | --sandbox]
        [--cores N]

Serves the dashboard (default run, compare mode, speed 1x) in this process and connects N websocket
clients from a second process; they speak viser's protocol, so the server does the same work as for
browsers (software-rendered browsers would load the 2 cores and distort the measure). For each N it
reports the server process's CPU (all its threads, as a share of one core), the real-time factor the
simulation held, and the bytes per second each client received. With one client it then moves the
k_d slider five times and measures, at the client, the time until the page's data reflect it (the
first message carrying the re-rendered equations, sent in the same batch as the plots). Last, if
Debian's chromium and playwright are there, a real page types k_d values into the slider's box and
times each from the Enter key to the δ plot's first redraw that shows the new run (software WebGL
draws the 3-D view on the same 2 cores, so this is an upper bound).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import multiprocessing as mp
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from report import Report, markdown_option  # (bench/report.py)

out = Report()

RECV_TIMEOUT = 10.0


def speed_probe(loops: int = 200_000) -> float:
    """This machine's speed at the moment: ns per iteration of a fixed pure-Python loop, the best
    of five (lower is quicker). Its speed drifts by up to half over a quarter of an hour, so a
    table's rows compare only beside it."""
    best = math.inf
    for _ in range(5):
        start, x = time.perf_counter(), 0
        for i in range(loops):
            x += i * i % 7
        best = min(best, time.perf_counter() - start)
    return 1e9 * best / loops


def text_box(raw: bytes, dctx, label: str) -> str | None:
    """The uuid of the text box labelled `label` if this frame of viser's socket creates it."""
    import msgspec

    size = int.from_bytes(raw[8:16], "little")
    body = dctx.decompress(raw[16 : 16 + size], max_output_size=1 << 28)
    if label.encode() not in body:
        return None
    for m in msgspec.msgpack.decode(body)["messages"]:
        if m.get("type") == "GuiTextMessage" and m.get("props", {}).get("label") == label:
            return str(m["uuid"])
    return None


def _client_main(
    url: str,
    n: int,
    warmup: float,
    seconds: float,
    slider: str | None,
    tab: str | None,
    out,
    cores: set[int] | None = None,
) -> None:
    """Runs in a separate process: n connections; report bytes per second each, and latencies.
    `tab`: each page reports it shows this tab of the plot panel, as a browser's page script does
    (app/charts/shown_tabs.py); None: it never reports (the server draws every tab for it). `cores`: the
    cores it runs on (--cores: those the server was not given)."""
    if cores:
        os.sched_setaffinity(0, cores)
    import msgspec
    import viser
    import websockets
    import zstandard
    from smc_lab.server.page_script import TABS_LABEL
    from viser import _messages

    async def connection(i: int, counts: list[int], start: float, stop: float, inbox: asyncio.Queue | None):
        count_stop = start + seconds
        async with websockets.connect(
            url, subprotocols=[f"viser-v{viser.__version__}"], max_size=None, compression=None
        ) as ws:
            # A browser announces itself with its camera; viser treats it as connected from then on.
            camera = _messages.ViewerCameraMessage(
                (1.0, 0.0, 0.0, 0.0),
                (3.0, -2.0, 1.7),
                1.0,
                0.01,
                100.0,
                1000,
                1600,
                (0.3, -0.6, 0.7),
                (0, 0, 1),
            )
            await ws.send(msgspec.msgpack.encode(camera.as_serializable_dict()))
            if inbox is not None:
                inbox.put_nowait(ws)
            dctx, reported = zstandard.ZstdDecompressor(), tab is None
            while time.time() < stop:
                try:
                    raw = await asyncio.wait_for(ws.recv(), timeout=RECV_TIMEOUT)
                except asyncio.TimeoutError:
                    continue
                if not reported:  # (the page's tabs box, once it comes: what the page script writes)
                    box = _tabs_box(raw, dctx)
                    if box is not None:
                        update = _messages.GuiUpdateMessage(box, {"value": json.dumps([tab])})
                        await ws.send(msgspec.msgpack.encode(update.as_serializable_dict()))
                        reported = True
                now = time.time()
                if start <= now < count_stop:
                    counts[i] += len(raw)
                if inbox is not None and i == 0:
                    await inbox.put((now, raw))

    def _tabs_box(raw: bytes, dctx) -> str | None:
        return text_box(raw, dctx, TABS_LABEL)

    async def latency(inbox: asyncio.Queue, ws) -> list[float]:
        dctx = zstandard.ZstdDecompressor()
        results = []
        for value in (1.5, 2.0, 2.5, 3.0, 1.0):
            # Drain what is queued, then move the slider and wait for its effect to come back.
            while not inbox.empty():
                inbox.get_nowait()
            message = _messages.GuiUpdateMessage(slider, {"value": value})
            sent = time.time()
            await ws.send(msgspec.msgpack.encode(message.as_serializable_dict()))
            needle = f"k_d = {value:g},".encode()
            while True:
                when, raw = await inbox.get()
                size = int.from_bytes(raw[8:16], "little")
                body = dctx.decompress(raw[16 : 16 + size], max_output_size=1 << 28)
                if needle in body:
                    results.append(when - sent)
                    break
            await asyncio.sleep(1.0)
        return results

    async def main() -> None:
        counts = [0] * n
        begin = time.time()
        start, stop = begin + warmup, begin + warmup + seconds
        inbox: asyncio.Queue | None = asyncio.Queue() if slider else None
        if slider:
            stop += 12.0  # time for the latency probes after the load window
        tasks = [
            asyncio.create_task(connection(i, counts, start, stop, inbox if i == 0 else None))
            for i in range(n)
        ]
        lat: list[float] = []
        if slider and inbox is not None:
            ws = await inbox.get()
            await asyncio.sleep(max(0.0, start + seconds - time.time()))
            lat = await latency(inbox, ws)
        await asyncio.gather(*tasks)
        out.send({"bytes_per_s": [c / seconds for c in counts], "latency_s": lat, "probe_ns": probe})

    probe = speed_probe()  # (in this process, before its pages connect: the server runs meanwhile)
    asyncio.run(main())


CATEGORIES = (
    ("simulation (laws, pinocchio, IK)", ("smc_core/simulation.py", "smc_core/laws.py", "smc_core/model.py",
                                          "smc_core/external.py", "smc_core/ik.py", "numba/")),
    ("log packing, snapshots, the run's loop", ("smc_core/log.py", "smc_core/live/")),
    ("plot windows and decimation", ("smc_core/decimate.py",)),
    ("charts: building their data", ("app/charts/",)),
    ("scene transforms", ("app/scene/arms.py", "app/scene/framing.py", "app/scene/instruments.py")),
    ("texts (markdown)", ("app/text/panels.py", "app/text/markdown.py", "app/text/notices.py")),
    ("the guard", ("app/access/guard.py", "app/access/checks.py", "app/access/uploads.py",
                   "app/access/refusals.py")),
    ("messages: building, serialising, sending", ("viser/", "msgspec", "websockets/", "zstandard")),
    ("event loop, threads, other", ("",)),
)  # fmt: skip
"""Where a sample's CPU goes: the first category, from the innermost frame outwards, that names one
of its frames' files (numpy and the standard library count for the code that called them). The
plot windows are `smc_core/live/windows.py`, checked before the rest of `smc_core/live/`."""


def _category(stack: str) -> str:
    frames = stack.split(";")[::-1]  # innermost first
    for frame in frames:
        if "smc_core/live/windows.py" in frame:
            return CATEGORIES[2][0]
        for name, files in CATEGORIES[:-1]:
            if any(f in frame for f in files):
                return name
    return CATEGORIES[-1][0]


def profile_shares(path: str) -> dict[str, float]:
    """py-spy's raw (collapsed) samples -> the share of the sampled CPU in each category."""
    counts: dict[str, int] = {name: 0 for name, _ in CATEGORIES}
    with open(path) as f:
        for line in f:
            stack, _, count = line.rstrip().rpartition(" ")
            if stack:
                counts[_category(stack)] += int(count)
    total = sum(counts.values()) or 1
    return {name: c / total for name, c in counts.items()}


def _profiler(seconds: float, path: str, pid: int | None = None):
    """py-spy sampling this process (or `pid`) for `seconds`: the thread that holds the GIL (a thread
    asleep in time.sleep or waiting in select reads as active to py-spy otherwise); None without
    py-spy."""
    import shutil

    spy = shutil.which("py-spy") or str(Path(sys.executable).with_name("py-spy"))
    if not Path(spy).exists():
        return None
    cmd = [spy, "record", "--pid", str(pid or os.getpid()), "--duration", str(max(1, int(seconds))),
           "--rate", "200", "--format", "raw", "--gil", "--nonblocking", "--output", path]  # fmt: skip
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


class SimClock:
    """How fast one run's simulated time went, from the snapshots the bench reads every 50 ms.

    `rtf`: the simulated time between the first and the last snapshot read, over the wall time
    between their publications (`LiveSnapshot.published`), so that how late a snapshot reached the
    server (a worker's, with twenty private runs, up to about 0.1 s) does not count as lost time.
    A run that starts over at its end (every 20 s) went on from its duration to 0: the step is its
    duration minus the last instant read, plus the new one (only where a lap fits in the wall time
    between the two snapshots; a Reset counts the new instant alone). A run whose newest snapshot
    is older than STALE at the last read (stopped, stalled, or its worker starved) is measured to
    that read less STALE, so that the time it has not published counts as lost.

    `read_sim`: the measure of the benchmarks before December 2026, the instants read at the bench's
    own clock, where a start-over counted only the new instant (it lost the last instants of each
    lap). Both blur a window of 10 s by up to about 1 %, and the slowest of twenty runs takes the
    worst: with twenty private runs it read 0.986-0.989 where `rtf` reads 0.997-0.999.
    """

    STALE = 0.25
    """[s]: five publication periods. Past it, the time since counts as lost, though a snapshot can
    be late without the run being behind (with 24 private runs the worst age read was 0.4 s): the
    measure errs low, not high."""

    def __init__(self, snap) -> None:
        self.first = self.last = snap
        self.sim = 0.0
        self.read_sim = 0.0
        self.last_read = time.monotonic()
        self.ages: list[float] = []
        """How old the newest snapshot was at each read [s] (at most a publication period, 50 ms,
        for one that reached the server at once)."""

    def read(self, snap) -> None:
        self.last_read = time.monotonic()
        self.ages.append(self.last_read - snap.published)
        last = self.last
        if snap.seq == last.seq:
            return
        t, t0 = snap.t_end, last.t_end
        self.read_sim += t - t0 if t >= t0 else t
        lap = snap.settings.config.duration - t0
        if t >= t0:
            self.sim += t - t0
        elif lap + t <= snap.settings.speed * (snap.published - last.published) + 0.1:
            self.sim += lap + t  # (went on through its end)
        else:
            self.sim += t  # (started over before its end: a Reset)
        self.last = snap

    @property
    def rtf(self) -> float:
        end = max(self.last.published, self.last_read - self.STALE)
        span = end - self.first.published
        return self.sim / span if span > 0 else 0.0

    @property
    def worst_age(self) -> float:
        return max(self.ages, default=0.0)


def _cpu_seconds(pids: list[int]) -> float:
    """User and system CPU time of these processes so far [s] (Linux: /proc/PID/stat)."""
    total = 0
    for pid in pids:
        fields = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()
        total += int(fields[11]) + int(fields[12])  # utime and stime, in clock ticks
    return total / os.sysconf("SC_CLK_TCK")


def measure(
    dash,
    n: int,
    seconds: float,
    warmup: float,
    with_latency: bool,
    tab: str | None = "Live plots",
    profile: str | None = None,
    client_cores: set[int] | None = None,
) -> dict:
    parent, child = mp.Pipe()
    slider = dash.view.controls.sliders["disturbance_scale"]._impl.uuid if with_latency else None
    url = dash.url.replace("http://", "ws://").replace("localhost", "127.0.0.1")
    proc = mp.get_context("spawn").Process(
        target=_client_main, args=(url, n, warmup, seconds, slider, tab, child, client_cores)
    )
    proc.start()
    time.sleep(warmup)
    # The runs to follow: the one shared run, or (--sandbox) each client's private run.
    runs = [dash.live] if dash.sandbox is None else [v.live for v in dash.sandbox.views.values()]
    spy = _profiler(seconds, profile) if profile else None
    workers = dash.workers.pids if dash.workers is not None else []
    worker_spy = _profiler(seconds, profile + ".worker", workers[0]) if profile and workers else None
    usage0 = resource.getrusage(resource.RUSAGE_SELF)
    workers0 = _cpu_seconds(workers)
    wall0 = time.perf_counter()
    clocks = [SimClock(run.snapshot()) for run in runs]
    while time.perf_counter() - wall0 < seconds:
        time.sleep(0.05)
        for clock, run in zip(clocks, runs):
            clock.read(run.snapshot())
    wall = time.perf_counter() - wall0
    usage1 = resource.getrusage(resource.RUSAGE_SELF)
    worker_cpu = _cpu_seconds(workers) - workers0
    cpu = (usage1.ru_utime - usage0.ru_utime) + (usage1.ru_stime - usage0.ru_stime)
    result = parent.recv()
    proc.join()
    for p in (spy, worker_spy):
        if p is not None:
            p.wait(60)
    return {
        "clients": n,
        "runs": len(runs),
        "cpu": cpu / wall,
        "worker_cpu": worker_cpu / wall,
        "rtf": min(c.rtf for c in clocks),
        "rtf_read": min(c.read_sim for c in clocks) / wall,
        "ages": [a for c in clocks for a in c.ages],
        "worst_age": max(c.worst_age for c in clocks),
        **result,
    }


# In the page: note when Enter is pressed in the k_d box, and the δ chart's first redraw after
# which the equations show the new k_d (they come in the same batch as the plots).
PROBE_JS = """(needle) => {
  const label = [...document.querySelectorAll("label[for]")].find((l) => l.textContent === "k_d disturbance");
  let row = label.parentElement;
  while (!row.querySelector("input:not([type=hidden])")) row = row.parentElement;
  const input = row.querySelector("input:not([type=hidden])");
  const chart = Object.values(window.__viserTestpoints.uplots).map((e) => e.chart)
    .find((c) => c && c.root.querySelector(".u-title").textContent.startsWith("δ̂"));
  window.__probe = {enter: null, drawn: null};
  const enter = (e) => {
    if (e.key === "Enter" && window.__probe.enter === null) window.__probe.enter = performance.now();
  };
  document.addEventListener("keydown", enter, {capture: true});  // the box may be re-rendered
  chart.hooks.draw = chart.hooks.draw || [];
  chart.hooks.draw.push(() => {
    const p = window.__probe;
    if (p.enter === null || p.drawn !== null) return;
    if (document.body.textContent.includes(needle)) p.drawn = performance.now();
  });
  input.focus(); input.select();
  return true;
}"""


def browser_latency(dash, values=(1.5, 2.0, 2.5, 3.0, 1.0)) -> list[float]:
    """Enter-to-redraw times [s] in headless Chromium; [] if it is not installed."""
    from smc_lab.server.headless import CHROMIUM, CHROMIUM_ARGS

    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        return []
    if not CHROMIUM.exists():
        return []
    import tempfile

    out = []
    with tempfile.TemporaryDirectory() as profile, sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            profile,
            executable_path=str(CHROMIUM),
            args=list(CHROMIUM_ARGS),
            viewport={"width": 1600, "height": 1000},
        )
        try:
            page = context.new_page()
            page.goto(dash.url)
            page.wait_for_function(
                "() => Object.values(window.__viserTestpoints?.uplots || {}).some((e) => e.chart)",
                timeout=60_000,
            )
            # The Plant tab holds the k_d slider: focus its tab and press Enter, as a keyboard user would.
            page.wait_for_function(
                "() => { const t = [...document.querySelectorAll('[role=tab][data-dock-tab]')]"
                ".find((e) => e.title === 'Plant'); t?.focus(); return !!t; }",
                timeout=30_000,
            )
            page.keyboard.press("Enter")
            page.wait_for_function(
                "() => [...document.querySelectorAll('label[for]')]"
                ".some((l) => l.textContent === 'k_d disturbance')",
                timeout=30_000,
            )
            time.sleep(2.0)
            for value in values:
                page.evaluate(PROBE_JS, f"k_d = {value:g},")
                page.keyboard.type(f"{value:g}")
                page.keyboard.press("Enter")
                page.wait_for_function("() => window.__probe.drawn !== null", timeout=30_000, polling=20)
                probe = page.evaluate("() => window.__probe")
                out.append((probe["drawn"] - probe["enter"]) / 1e3)
                page.evaluate("() => document.activeElement && document.activeElement.blur()")
                time.sleep(1.0)
        finally:
            context.close()
    return out


_SPIN = """
import os, sys
os.nice(19)
if len(sys.argv) > 1:  # (every core the bench was given, not only the server's: --cores)
    os.sched_setaffinity(0, {int(c) for c in sys.argv[1].split(",")})
parent = os.getppid()
while os.getppid() == parent:  # (it ends when the bench does, even killed)
    for _ in range(1_000_000):
        pass
"""
"""A busy loop at the lowest priority, for --awake."""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=10.0, help="measurement window per client count")
    ap.add_argument(
        "--repeats", type=int, default=1, help="measure each client count this many times (default: 1)"
    )
    ap.add_argument("--clients", default="1,5,20", help="comma-separated client counts")
    ap.add_argument("--no-browser", action="store_true", help="skip the latency measured in Chromium")
    ap.add_argument(
        "--profile",
        action="store_true",
        help="with the first client count, sample the server with py-spy (pip install py-spy) and say "
        "where its CPU goes",
    )
    ap.add_argument(
        "--classroom",
        action="store_true",
        help="serve classroom roles with every client watching (greyed controls), as a class does",
    )
    ap.add_argument(
        "--sandbox",
        action="store_true",
        help="serve --sandbox: every client gets a private run (the real-time factor is the slowest run's)",
    )
    ap.add_argument(
        "--workers",
        type=int,
        default=None,
        help="with --sandbox: the worker processes of the private runs (the dashboard's --sandbox-workers; "
        "default: one per core; 0: in the server's process)",
    )
    ap.add_argument(
        "--awake",
        action="store_true",
        help="keep every core awake meanwhile, with a busy loop per core at the lowest priority (nice "
        "19): on this virtual machine a core is slow for a while after it sleeps, and the dashboard's "
        "work comes in bursts 20 times a second (bench_wake.py)",
    )
    ap.add_argument(
        "--tab",
        default="Live plots",
        help="the plot panel's tab each client says it shows, as a browser's page script does (default: "
        "Live plots, the tab a page opens on); 'none': the clients never say (every tab is drawn)",
    )
    ap.add_argument(
        "--cores",
        type=int,
        default=None,
        help="run the server and its worker processes on this many cores (the first ones this process "
        "may use), and the clients on the others: how the private runs scale with the cores (Linux)",
    )
    markdown_option(ap)
    args = ap.parse_args()
    client_cores: set[int] | None = None
    usable: list[int] = []
    if args.cores is not None:
        usable = sorted(os.sched_getaffinity(0))
        if not 1 <= args.cores <= len(usable):
            ap.error(f"--cores takes 1 to {len(usable)} here")
        client_cores = set(usable[args.cores :]) or set(usable)
        os.sched_setaffinity(0, set(usable[: args.cores]))  # (before the workers start: they inherit it)
    tab = None if args.tab.lower() == "none" else args.tab

    from smc_lab.dashboard import Dashboard

    counts = [int(x) for x in args.clients.split(",")]
    if args.sandbox:
        dash = Dashboard(
            port=0,
            verbose=False,
            classroom=True,
            local_drives=False,
            sandbox=max(counts),
            sandbox_workers=args.workers,
        )
    else:
        dash = Dashboard(port=0, verbose=False, classroom=args.classroom, local_drives=not args.classroom)
    spinners: list[subprocess.Popen] = []
    try:
        if args.awake:
            spin = [sys.executable, "-c", _SPIN, *([",".join(map(str, usable))] if usable else [])]
            spinners = [subprocess.Popen(spin) for _ in range(len(usable) or os.cpu_count() or 1)]
        while dash.live.snapshot() is None or dash.live.snapshot().status != "running":
            time.sleep(0.1)
        time.sleep(2.0)
        rows = []
        spy_file = str(Path(tempfile.mkdtemp()) / "spy.txt") if args.profile else None
        for i, n in enumerate(counts):
            latency = i == 0 and not (args.sandbox or args.classroom)  # (a watcher's slider is refused)
            warmup = 3.0 + (n if args.sandbox else 0)
            spy = spy_file if i == 0 else None
            tries = [
                measure(
                    dash,
                    n,
                    args.seconds,
                    warmup,
                    with_latency=latency and r == 0,
                    tab=tab,
                    profile=spy if r == 0 else None,
                    client_cores=client_cores,
                )
                for r in range(max(1, args.repeats))
            ]
            rows.append(
                {
                    **tries[0],
                    "cpus": [t["cpu"] for t in tries],
                    "worker_cpus": [t["worker_cpu"] for t in tries],
                    "rtfs": [t["rtf"] for t in tries],
                    "rtfs_read": [t["rtf_read"] for t in tries],
                    "ages": [a for t in tries for a in t["ages"]],
                    "worst_age": max(t["worst_age"] for t in tries),
                    "probes": [t["probe_ns"] for t in tries],
                }
            )
        what = (
            "a private run per client"
            if args.sandbox
            else "one shared run, every client watching"
            if args.classroom
            else "one shared run"
        )
        pool = dash.workers
        where = f", in {pool.processes} worker process(es)" if pool is not None else ""
        awake = "; every core kept awake by a busy loop at nice 19" if args.awake else ""
        if args.cores is not None:
            awake += (
                f"; the server and its workers on {args.cores} of the {len(usable)} cores, the clients "
                f"on {'the others' if client_cores.isdisjoint(os.sched_getaffinity(0)) else 'all'}"
            )
        out(
            f"# Dashboard load (default run, compare mode, 1x, {what}{where}; each client shows "
            f"{'the ' + repr(tab) + ' tab' if tab else 'every tab (it never says which)'}; server = this "
            f"process, all threads{awake})\n"
        )
        reps = max(1, args.repeats)
        median = f", median of {reps}" if reps > 1 else ""
        cpu_head = "server CPU [% of one core]" + median
        rtf_head = "real-time factor (slowest run)" + (f", each of {reps} windows" if reps > 1 else "")
        workers_head = f" workers' CPU [% of one core]{median} |" if pool is not None else ""
        read_head = "the same, read at the bench's clock (the measure before December 2026)"
        age_head = "age of a run's newest snapshot when read [ms], median / 95 % / worst"
        probe_head = "machine speed before each window [ns per loop, lower is quicker]"
        out(
            f"| clients | runs | {cpu_head} |{workers_head} {rtf_head} | {read_head} | {age_head} "
            f"| KiB/s per client | {probe_head} |"
        )
        out("|---|---|---|---|---|---|---|---|" + ("---|" if pool is not None else ""))
        for r in rows:
            per = statistics.mean(r["bytes_per_s"]) / 1024
            cpu = statistics.median(r["cpus"])
            rtf = " / ".join(f"{x:.3f}" for x in r["rtfs"])
            read = " / ".join(f"{x:.3f}" for x in r["rtfs_read"])
            w = f" {100 * statistics.median(r['worker_cpus']):.1f} |" if pool is not None else ""
            ages = sorted(r["ages"])
            age = (
                f"{1e3 * statistics.median(ages):.0f} / {1e3 * ages[int(0.95 * (len(ages) - 1))]:.0f} / "
                f"{1e3 * r['worst_age']:.0f}"
            )
            probes = " / ".join(f"{x:.0f}" for x in r["probes"])
            out(
                f"| {r['clients']} | {r['runs']} | {100 * cpu:.1f} |{w} {rtf} | {read} | {age} | {per:.0f} "
                f"| {probes} |"
            )
        lat = rows[0].get("latency_s")
        if lat:
            out(
                f"\nslider -> plots latency at the client over {len(lat)} moves: median "
                f"{1e3 * statistics.median(lat):.0f} ms, max {1e3 * max(lat):.0f} ms"
            )
        if spy_file is not None:
            shares = profile_shares(spy_file) if Path(spy_file).stat().st_size else {}
            cpu = 100 * rows[0]["cpu"]
            out(f"\n# Where the server's CPU goes, {counts[0]} client(s): {cpu:.1f} % of a core (py-spy)\n")
            out("| part | share of the server's CPU | % of one core |")
            out("|---|---|---|")
            for name, share in sorted(shares.items(), key=lambda kv: -kv[1]):
                out(f"| {name} | {share:.0%} | {cpu * share:.1f} |")
            if not shares:
                out("| (py-spy is not installed: pip install py-spy) | | |")
            worker_file = Path(spy_file + ".worker")
            if worker_file.exists() and worker_file.stat().st_size:
                shares = profile_shares(str(worker_file))
                cpu = 100 * rows[0]["worker_cpu"] / max(1, dash.workers.processes)
                out(f"\n# Where a worker process's CPU goes: {cpu:.1f} % of a core (py-spy)\n")
                out("| part | share of the worker's CPU | % of one core |")
                out("|---|---|---|")
                for name, share in sorted(shares.items(), key=lambda kv: -kv[1]):
                    if share > 0:
                        out(f"| {name} | {share:.0%} | {cpu * share:.1f} |")
        seen = [] if args.no_browser or args.sandbox or args.classroom else browser_latency(dash)
        if seen:
            out(
                f"slider -> redrawn plot in headless Chromium over {len(seen)} moves (Enter to uPlot draw): "
                f"median {1e3 * statistics.median(seen):.0f} ms, max {1e3 * max(seen):.0f} ms"
            )
        out.save(args.markdown)
    finally:
        dash.close()
        for spinner in spinners:
            spinner.kill()


if __name__ == "__main__":
    main()
