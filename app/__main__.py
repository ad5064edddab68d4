"""python -m app [--host 127.0.0.1] [--port 8080] [--urdf PATH] [--ee FRAME]: serve the dashboard."""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

from smc_core import DEFAULT_URDF, SmcError

LOOPBACK = ("127.0.0.1", "localhost", "::1")


def main(argv: list[str] | None = None) -> int:
    """Parse the flags, serve until Ctrl-C; returns the exit code."""
    ap = argparse.ArgumentParser(prog="python -m app", description="smc-lab's live dashboard (viser).")
    ap.add_argument(
        "--host", default="127.0.0.1", help="address to bind (default: 127.0.0.1, this machine only)"
    )
    ap.add_argument("--port", type=int, default=8080, help="port (default: 8080; the next free one if busy)")
    ap.add_argument(
        "--urdf", type=Path, default=DEFAULT_URDF, help="robot description (default: the letter's arm)"
    )
    ap.add_argument("--ee", default="ee", help="end-effector frame (default: ee)")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    if args.host not in LOOPBACK:
        print(
            f"WARNING: serving on {args.host}: anyone who can reach this machine can open the page "
            "and change the run.",
            file=sys.stderr,
        )
    from .dashboard import Dashboard  # after the warning: importing viser takes a moment

    try:
        dash = Dashboard(host=args.host, port=args.port, urdf=args.urdf, ee_frame=args.ee, verbose=False)
    except SmcError as exc:
        print(f"smc-lab: error: {exc}", file=sys.stderr)
        return 2
    print(f"smc-lab dashboard: {dash.url}  (Ctrl-C to stop)", flush=True)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        pass
    finally:
        dash.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
