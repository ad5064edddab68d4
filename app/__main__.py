"""python -m app [--host 127.0.0.1] [--port 8080] [--urdf PATH] [--ee FRAME] [--open PATH]: serve the
dashboard."""

from __future__ import annotations

import argparse
import contextlib
import errno
import itertools
import logging
import signal
import socket
import sys
import threading
from pathlib import Path

from smc_core import DEFAULT_URDF, SmcError
from smc_core.arguments import OneLineParser

LOOPBACK = ("127.0.0.1", "localhost", "::1")
DEFAULT_PORT = 8080
PER_WORKER = 10
"""Private runs per worker process that --sandbox allows by default: on this 2-core machine, with
a worker per core, 20 kept real time in every window measured and 24 to 28 in most (the cores are
full from 20 on), 16 to 20 with their pages served as well as one's, and the default is 20; on
one core (a worker), 18 kept real time and 16 were served as well as one, and the default is 10
(docs/performance.md)."""
IN_PROCESS = 8
"""Private runs --sandbox allows by default with --sandbox-workers 0 (all in the server): 8 kept
real time in every window measured on this machine, 10 in all but one (docs/performance.md)."""
MOST_BY_DEFAULT = 24
"""The default's bound whatever the cores, the most measured: the pages of every run are served by
one interpreter (about 3 % of a core per private page, docs/performance.md)."""
MAX_SANDBOXES = 64
_AUTO = -1


def default_sandboxes(workers: int | None) -> int:
    """What --sandbox allows when it is given no N: PER_WORKER per worker process (by default one
    per core), at most MOST_BY_DEFAULT; IN_PROCESS without workers."""
    from smc_core.live.remote import default_processes

    if workers == 0:
        return IN_PROCESS
    return min(MOST_BY_DEFAULT, PER_WORKER * (workers or default_processes()))


class StartError(Exception):
    """The server cannot start as asked; the text says why in one line."""


def _port(text: str) -> int:
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a port number: {text!r}") from None
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"a port is 0 to 65535, got {port}")
    return port


def _sandboxes(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number of private runs: {text!r}") from None
    if not 1 <= n <= MAX_SANDBOXES:
        raise argparse.ArgumentTypeError(f"--sandbox takes 1 to {MAX_SANDBOXES} private runs, got {n}")
    return n


def _workers(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number of worker processes: {text!r}") from None
    if not 0 <= n <= MAX_SANDBOXES:
        raise argparse.ArgumentTypeError(f"--sandbox-workers takes 0 to {MAX_SANDBOXES} processes, got {n}")
    return n


def _free(host: str, port: int) -> bool:
    """Whether `port` can be bound on `host`; StartError if `host` is not an address of this machine."""
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except socket.gaierror as exc:
        raise StartError(f"cannot resolve --host {host!r}: {exc.strerror}") from None
    family, kind, proto, _, address = infos[0]
    with socket.socket(family, kind, proto) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind(address)
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                return False
            if exc.errno == errno.EADDRNOTAVAIL:
                raise StartError(f"--host {host} is not an address of this machine") from None
            raise StartError(f"cannot bind {host}:{port}: {exc.strerror or exc}") from None
    return True


def choose_port(host: str, port: int | None, fallback: bool) -> tuple[int, str | None]:
    """The port to serve on and a note to print, or StartError.

    Without --port the default's next free port is taken (and said); with --port a taken port is
    refused unless `fallback`.
    """
    wanted = DEFAULT_PORT if port is None else port
    if wanted == 0 or _free(host, wanted):
        return wanted, None
    if port is not None and not fallback:
        raise StartError(f"port {wanted} is in use (choose another --port, or add --port-fallback)")
    for candidate in range(wanted + 1, min(wanted + 100, 65536)):
        if _free(host, candidate):
            return candidate, f"port {wanted} is in use: serving on port {candidate} instead"
    raise StartError(f"ports {wanted} to {wanted + 99} are all in use")


def parser() -> argparse.ArgumentParser:
    """The command line of `python -m app` (and `make run`)."""
    ap = OneLineParser(prog="python -m app", description="smc-lab's live dashboard (viser).")
    ap.add_argument(
        "--host", default="127.0.0.1", help="address to bind (default: 127.0.0.1, this machine only)"
    )
    ap.add_argument(
        "--port", type=_port, default=None, help=f"port (default: {DEFAULT_PORT}, or the next free one)"
    )
    ap.add_argument(
        "--port-fallback", action="store_true", help="if --port is in use, take the next free port"
    )
    ap.add_argument(
        "--allow-origin",
        action="append",
        default=[],
        metavar="URL",
        help="also accept pages served from this origin (a reverse proxy's https://host); repeatable",
    )
    ap.add_argument(
        "--allow-host",
        action="append",
        default=[],
        metavar="NAME",
        help="also accept this host name in the page's URL (a DNS name of this machine); repeatable",
    )
    ap.add_argument(
        "--urdf", type=Path, default=DEFAULT_URDF, help="robot description (default: the letter's arm)"
    )
    ap.add_argument("--ee", default="ee", help="end-effector frame (default: ee)")
    ap.add_argument(
        "--presenter",
        action="store_true",
        help="start in presenter view: larger plots and type, for a projector (a switch on the page too)",
    )
    ap.add_argument(
        "--open",
        type=Path,
        default=None,
        metavar="PATH",
        help="start on a recording: a smc-sim run output folder, or Record's zip, paused for the timeline",
    )
    ap.add_argument(
        "--sandbox",
        type=_sandboxes,
        nargs="?",
        const=_AUTO,
        default=0,
        metavar="N",
        help="classroom roles, and every page but the presenter's gets a private run of its own, at most "
        f"N at once (default {PER_WORKER} per worker process, at most {MOST_BY_DEFAULT}: on two cores "
        "20 keep real time; a run that cannot says so on its page)",
    )
    ap.add_argument(
        "--sandbox-workers",
        type=_workers,
        default=None,
        metavar="P",
        help="with --sandbox: the worker processes the private runs simulate in (default: one per core; "
        "0: in the server's own process)",
    )
    ap.add_argument(
        "--classroom",
        action="store_true",
        help="classroom roles on this machine too: every page watches until it enters the presenter key "
        "(on by itself with a --host other than loopback, where pages on this machine drive)",
    )
    return ap


def lan_addresses() -> list[str]:
    """This machine's IPv4 addresses other than loopback, from its own name and (on Linux) the
    kernel's table of local addresses: nothing is sent; empty if it knows none."""
    found: set[str] = set()
    with contextlib.suppress(OSError):
        found.update(str(i[4][0]) for i in socket.getaddrinfo(socket.gethostname(), None, socket.AF_INET))
    try:  # Linux: the kernel's own table of local addresses
        lines = Path("/proc/net/fib_trie").read_text(encoding="ascii", errors="replace").splitlines()
    except OSError:
        lines = []
    for before, line in itertools.pairwise(lines):
        if line.strip() == "/32 host LOCAL":
            found.add(before.split()[-1])
    return sorted(a for a in found if not a.startswith("127."))


def main(argv: list[str] | None = None) -> int:
    """Parse the flags, serve until Ctrl-C or SIGTERM; returns the exit code."""
    ap = parser()
    try:
        args = ap.parse_args(argv)
    except SystemExit as exc:  # argparse has printed its one-line usage error
        return 0 if exc.code == 0 else 2
    if args.sandbox == _AUTO:
        args.sandbox = default_sandboxes(args.sandbox_workers)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    from .server.memory import limit_malloc_arenas

    limit_malloc_arenas()  # before the server's threads: its memory stays flat over a long session
    try:
        port, note = choose_port(args.host, args.port, args.port_fallback)
    except StartError as exc:
        print(f"smc-lab: error: {exc}", file=sys.stderr)
        return 2
    if note:
        print(f"smc-lab: {note}", file=sys.stderr)
    classroom = args.classroom or args.host not in LOOPBACK or bool(args.sandbox)
    recording = None
    if args.open is not None:
        from smc_core.recording import read_recording

        try:
            recording = read_recording(args.open)
        except SmcError as exc:
            print(f"smc-lab: error: --open: {exc}", file=sys.stderr)
            return 2
    from .access.guard import GuardLimits
    from .dashboard import Dashboard  # after the checks: importing viser takes a moment

    limits = GuardLimits(allowed_hosts=tuple(args.allow_host), allowed_origins=tuple(args.allow_origin))
    try:
        dash = Dashboard(
            host=args.host,
            port=port,
            urdf=args.urdf,
            ee_frame=args.ee,
            verbose=False,
            limits=limits,
            presenter=args.presenter,
            classroom=classroom,
            local_drives=not args.classroom,
            sandbox=args.sandbox,
            sandbox_workers=args.sandbox_workers,
        )
    except (SmcError, RuntimeError) as exc:
        print(f"smc-lab: error: {exc}", file=sys.stderr)
        return 2
    if recording is not None:
        try:
            dash.open(recording)
        except SmcError as exc:
            dash.close()
            print(f"smc-lab: error: --open: {exc}", file=sys.stderr)
            return 2
    print(f"smc-lab dashboard: {dash.url}  (Ctrl-C to stop)", flush=True)
    if args.host in ("0.0.0.0", "::"):  # every interface: the address students type is the LAN's
        found = lan_addresses()
        where = ", ".join(f"http://{a}:{dash.server.get_port()}" for a in found)
        print(f"smc-lab: on the network: {where or 'this machine’s address on the network'}", flush=True)
    if recording is not None:
        print(f"smc-lab: replaying {args.open}, paused at its end: scrub the timeline", flush=True)
    if dash.classroom is not None:
        others = "every page" if args.classroom else "any other page"
        does = f"has a private run ({args.sandbox} at most)" if args.sandbox else "watches"
        print(
            f"smc-lab: serving on {args.host}: "
            + ("" if args.classroom else "pages on this machine drive the run; ")
            + f"{others} {does} until it enters the presenter key {dash.classroom.key}",
            flush=True,
        )
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        while not stop.wait(1.0):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        dash.close()
    return 0


def run() -> None:
    """The `smc-lab` command."""
    raise SystemExit(main())


if __name__ == "__main__":
    run()
