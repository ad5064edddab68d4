"""Atomic file writes (smc_core._files): a signal at the worst moment leaves no temporary file."""

from __future__ import annotations

import subprocess
import sys

SIGNAL_INSIDE = """
import os, signal, sys, tempfile

made = getattr(tempfile, {maker!r})

def signalled(*args, **kwargs):  # a SIGTERM the moment the temporary file or folder exists
    out = made(*args, **kwargs)
    os.kill(os.getpid(), signal.SIGTERM)
    return out

setattr(tempfile, {maker!r}, signalled)
{then}
"""


def _run(maker: str, then: str, folder) -> subprocess.CompletedProcess:
    """A Python process that runs `then` (with sys.argv[1] = folder), tempfile's `maker` sending it
    SIGTERM the moment it has made its file or folder."""
    code = SIGNAL_INSIDE.format(maker=maker, then=then)
    return subprocess.run(
        [sys.executable, "-c", code, str(folder)], capture_output=True, text=True, timeout=120
    )


def test_a_signal_the_moment_the_temporary_file_is_made_leaves_nothing(tmp_path):
    """write_atomic interrupted by SIGTERM just after its temporary file is made: neither the file
    nor its temporary one is left in the folder."""
    proc = _run(
        "mkstemp",
        "signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))\n"
        "from smc_core._files import write_atomic\n"
        'write_atomic(os.path.join(sys.argv[1], "trials.csv"), "a,b\\n1,2\\n")',
        tmp_path,
    )
    assert proc.returncode == 143, proc.stderr
    assert list(tmp_path.iterdir()) == []


def test_a_signal_the_moment_the_staging_folder_is_made_leaves_no_temporary_folder(tmp_path):
    """smc-sim run interrupted by SIGTERM just after its staging folder is made (before the files
    are written into it): it ends with its one line and code 143, and --out holds nothing of it."""
    proc = _run(
        "mkdtemp",
        "from smc_core.cli import main\n"
        'sys.exit(main(["run", "--out", sys.argv[1], "--duration", "1", "--controller", "smc"]))',
        tmp_path,
    )
    assert proc.returncode == 143 and proc.stderr.count("\n") == 1, proc.stderr
    assert list(tmp_path.iterdir()) == []
