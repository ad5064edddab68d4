"""`smc-sim export-html`: one self-contained HTML page of a run folder (the arms' playback and the
run's plots), added to the core's command line through its plugin entry point
(`smc_core.arguments.PLUGIN_GROUP`), so that the core imports nothing of the dashboard.

This module is imported to build smc-sim's parser: it imports nothing heavy until `run`.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from smc_core import robots, settings_file
from smc_core.recording import SETTINGS
from smc_core.user_files import read_bytes, write_atomic

HELP = "one self-contained HTML page of a run folder: the arms' playback and the run's plots"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """export-html's flags."""
    parser.add_argument("folder", type=Path, help="an smc-sim run --out folder")
    parser.add_argument(
        "--html", type=Path, default=None, help="the page to write (default: FOLDER/smc-lab.html)"
    )
    parser.add_argument(
        "--robot",
        default=None,
        choices=tuple(robots.ROBOTS),
        help="the run's arm (default: the one its settings.json names, else arm3)",
    )
    parser.add_argument("--urdf", type=Path, default=None, help="the run's URDF instead of a named arm")
    parser.add_argument("--ee", default=None, help="end-effector frame of --urdf (default: ee)")


def run(args: argparse.Namespace) -> int:
    """Write the page; SmcError (one line, exit 2) for a folder that is not a whole run."""
    from .export_html import export_html

    robot, urdf, ee = args.robot, args.urdf, args.ee
    stored = args.folder / SETTINGS
    lock = None
    if robot is None and urdf is None and os.path.lexists(stored):  # the arm the run says it ran
        choice = settings_file.loads(read_bytes(stored, settings_file.MAX_BYTES, "settings file")).robot
        robot = choice.name if choice.urdf is None else None
        urdf, ee = (Path(choice.urdf), choice.ee_frame) if choice.urdf is not None else (None, ee)
        lock = dict(choice.lock) or None
    _, model = robots.resolve(robot, urdf=urdf, ee_frame=ee, lock=lock)
    target = args.html if args.html is not None else args.folder / "smc-lab.html"
    page = export_html(args.folder, model)
    write_atomic(target, page)  # whole or not at all (a full disk left half a page)
    print(f"wrote {target}: open it in a browser (no server needed)")
    return 0
