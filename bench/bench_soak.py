"""Benchmark: the server's memory over a long session of everything that builds or reads a file.

    .venv/bin/python bench/bench_soak.py [--minutes 10] [--period 20] [--warmup 150] [--markdown FILE]

Starts `python -m app` in a process of its own (its RSS is what is measured, nothing of this
script's) and drives it over viser's protocol as pages would. One page reads all along; every
`--period` seconds it clicks Record and waits for the zip, clicks Export PNG, clicks Save settings,
uploads the zip back through Open recording and the settings through Load settings, sends Load
settings a file over its cap (refused at its start, its parts dropped), switches the arm (the five
arms in turn) and plays, and a second page joins while the last one leaves. The server's RSS,
threads and open files are sampled every 5 s; at the end it prints them each minute, the floor and
peak after the warm-up (`--warmup` s: every arm loaded once), and a verdict: FLAT if the median of
the last two minutes is within 10 % of the median of the two after the warm-up.
`--markdown FILE` also writes the table and the verdict there (the docs include
docs/bench/soak.md).
"""

from __future__ import annotations

import argparse
import os
import socket
import statistics
import subprocess
import sys
import time
import uuid
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from report import markdown_option, print_and_write  # noqa: E402
from viser import _messages  # noqa: E402
from wsclient import WsClient  # noqa: E402

from smc_core import robots  # noqa: E402


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def serve(stderr: int = subprocess.DEVNULL) -> tuple[subprocess.Popen, str]:
    """`python -m app` on a free loopback port in a process of its own, and its websocket URL."""
    port = _free_port()
    server = subprocess.Popen(
        [sys.executable, "-m", "app", "--port", str(port)],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=stderr,
        text=True,
    )
    return server, f"ws://127.0.0.1:{port}"


def _proc(pid: int) -> tuple[int, int, int]:
    """RSS [MB], threads and open files of a process (Linux)."""
    fields = {}
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            key, _, value = line.partition(":")
            fields[key] = value.split()
    return int(fields["VmRSS"][0]) // 1024, int(fields["Threads"][0]), len(os.listdir(f"/proc/{pid}/fd"))


class Page:
    """A page that reads everything and finds widgets by their label."""

    def __init__(self, url: str) -> None:
        self.client = WsClient(url)
        self.widgets: dict[str, str] = {}  # label -> uuid (the latest widget of that label)
        self.downloads: dict[str, dict] = {}  # transfer uuid -> {name, parts, count}
        self.files: dict[str, bytes] = {}  # finished downloads by file name

    @classmethod
    def connect(cls, url: str, timeout: float = 60.0) -> Page:
        """A page, once the server (just started) takes connections."""
        deadline = time.monotonic() + timeout
        while True:
            try:
                return cls(url)
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.5)

    def pump(self) -> None:
        """Read what arrived (and drop the raw frames: this script must not grow either)."""
        messages = self.client.messages()
        self.client.received.clear()
        for m in messages:
            kind, props = m.get("type", ""), m.get("props") or {}
            if kind.startswith("Gui") and isinstance(props.get("label"), str) and "uuid" in m:
                self.widgets[props["label"]] = m["uuid"]
            elif kind == "FileTransferStartDownload":
                d = {"name": m["filename"], "n": m["part_count"], "parts": {}}
                self.downloads[m["transfer_uuid"]] = d
            elif kind == "FileTransferPart" and m.get("transfer_uuid") in self.downloads:
                d = self.downloads[m["transfer_uuid"]]
                d["parts"][m["part_index"]] = m["content"]
                if len(d["parts"]) == d["n"]:
                    self.files[d["name"]] = b"".join(d["parts"][i] for i in range(d["n"]))
                    del self.downloads[m["transfer_uuid"]]

    def wait_for(self, what, timeout: float = 60.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.pump()
            value = what()
            if value:
                return value
            time.sleep(0.1)
        raise TimeoutError("the server did not answer in time")

    def click(self, label: str) -> None:
        self.client.send(_messages.GuiUpdateMessage(self.widgets[label], {"value": True}))

    def choose(self, label: str, value: str) -> None:
        self.client.send(_messages.GuiUpdateMessage(self.widgets[label], {"value": value}))

    def download(self, label: str, name: str) -> bytes:
        self.files.pop(name, None)
        self.click(label)
        try:
            return self.wait_for(lambda: self.files.get(name), 120.0)
        except TimeoutError:
            raise TimeoutError(f"no {name} after clicking {label}") from None

    def upload(self, label: str, name: str, mime: str, data: bytes) -> None:
        button, transfer, size = self.widgets[label], str(uuid.uuid4()), 1 << 20
        parts = [data[i : i + size] for i in range(0, len(data), size)] or [b""]
        start = _messages.FileTransferStartUpload(button, transfer, name, mime, len(parts), len(data))
        self.client.send(start)
        for i, part in enumerate(parts):
            self.client.send(_messages.FileTransferPart(button, transfer, i, part))

    def close(self) -> None:
        self.client.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--period", type=float, default=20.0, help="seconds between two cycles")
    ap.add_argument("--warmup", type=float, default=150.0, help="seconds left out of the verdict")
    markdown_option(ap)
    args = ap.parse_args()
    server, url = serve(subprocess.PIPE)
    samples: list[tuple[float, int, int, int]] = []
    errors = cycles = 0
    try:
        page = Page.connect(url)
        page.wait_for(lambda: "Record" in page.widgets and "Open recording" in page.widgets)
        time.sleep(5.0)  # (a run to record)
        arms = list(robots.ROBOTS)
        guests: list[Page] = []
        start = time.monotonic()
        stop = start + args.minutes * 60.0
        next_cycle = start
        while time.monotonic() < stop:
            now = time.monotonic()
            samples.append((now - start, *_proc(server.pid)))
            if now >= next_cycle:
                next_cycle += args.period
                cycles += 1
                try:
                    zipped = page.download("Record", "smc-lab-session.zip")
                    page.download("Export PNG", "smc-lab-plots.png")
                    settings = page.download("Save settings", "smc-lab-settings.json")
                    page.upload("Open recording", "session.zip", "application/zip", zipped)
                    time.sleep(2.0)
                    page.upload("Load settings", "settings.json", "application/json", settings)
                    time.sleep(2.0)
                    page.upload("Load settings", "big.json", "application/json", b" " * (3 << 20))
                    page.pump()
                    page.choose("Robot", arms[cycles % len(arms)])
                    time.sleep(3.0)  # (the arm loads; the opened recording left the run paused)
                    page.pump()
                    page.choose("Run", "Play")
                    guests.append(Page(url))
                    if len(guests) > 1:
                        guests.pop(0).close()
                except Exception as exc:  # say what failed and go on: the verdict counts them
                    errors += 1
                    print(f"cycle {cycles}: {type(exc).__name__}: {exc}", file=sys.stderr)
                for guest in guests:
                    guest.pump()
            page.pump()
            time.sleep(max(0.0, min(5.0, stop - time.monotonic())))
        for guest in guests:
            guest.close()
        page.close()
    finally:
        server.terminate()
        try:
            _, err = server.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            server.kill()
            _, err = server.communicate()
    out = [f"{cycles} cycles of {args.period:g} s in {args.minutes:g} min, {errors} failed.", ""]
    if "Traceback" in err or errors:
        print("the server's log ends:\n" + err[-3000:])
    out += ["| minute | server RSS [MB] | threads | open files |", "|---|---|---|---|"]
    for minute in range(int(args.minutes) + 1):
        rows = [s for s in samples if minute * 60 <= s[0] < (minute + 1) * 60]
        if rows:
            rss = [r[1] for r in rows]
            out.append(f"| {minute} | {min(rss)}–{max(rss)} | {rows[-1][2]} | {rows[-1][3]} |")
    after = [s for s in samples if s[0] >= args.warmup]
    if len(after) >= 4:
        first = statistics.median(s[1] for s in after if s[0] < args.warmup + 120)
        last = statistics.median(s[1] for s in after if s[0] >= samples[-1][0] - 120)
        peak, floor = max(s[1] for s in after), min(s[1] for s in after)
        verdict = "FLAT" if last <= first * 1.10 else "GROWING"
        out += [
            "",
            f"After the {args.warmup:g} s warm-up: floor {floor} MB, peak {peak} MB; median of the first two "
            f"minutes {first:.0f} MB, of the last two {last:.0f} MB: **{verdict}** "
            f"({100 * (last / first - 1):+.1f} %).",
        ]
    else:
        out += ["", "Too short for a verdict."]
    print_and_write(out, args.markdown)


if __name__ == "__main__":
    main()
