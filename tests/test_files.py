"""Atomic file writes (smc_core._files): a signal at the worst moment leaves no temporary file."""

from __future__ import annotations

import subprocess
import sys

SIGNAL_AS_THE_FILE_IS_MADE = """
import os, signal, sys, tempfile

signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
made = tempfile.mkstemp

def mkstemp(*args, **kwargs):  # a SIGTERM the moment the temporary file exists
    made_now = made(*args, **kwargs)
    os.kill(os.getpid(), signal.SIGTERM)
    return made_now

tempfile.mkstemp = mkstemp
from smc_core._files import write_atomic
write_atomic(os.path.join(sys.argv[1], "trials.csv"), "a,b\\n1,2\\n")
sys.exit(0)  # (not reached: the signal ends it)
"""


def test_a_signal_the_moment_the_temporary_file_is_made_leaves_nothing(tmp_path):
    """write_atomic interrupted by SIGTERM just after its temporary file is made: neither the file
    nor its temporary one is left in the folder."""
    proc = subprocess.run(
        [sys.executable, "-c", SIGNAL_AS_THE_FILE_IS_MADE, str(tmp_path)], capture_output=True, text=True
    )
    assert proc.returncode == 143, proc.stderr
    assert list(tmp_path.iterdir()) == []
