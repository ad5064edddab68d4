"""smc-sim's console script, whose first lines hold the signal contract before anything heavy loads.

The command line's modules import pinocchio, numba and numpy (0.3-0.5 s). A SIGINT or SIGTERM in
that time used to give a traceback or death by the signal; here the handlers are installed first
(this module and the package's `__init__` import nothing heavy), and a signal during the imports
ends the process with the contract's one line and 130 or 143: nothing has been written yet, so the
output folder is as it was. `cli.main` takes over the signals once it starts.
"""

from __future__ import annotations

import os
import signal
import sys
from typing import NoReturn

_WORDS = {signal.SIGINT: "interrupted", signal.SIGTERM: "terminated"}


def _early(signum: int, frame: object) -> None:
    sys.stderr.write(f"smc-sim: {_WORDS[signal.Signals(signum)]}; the output folder is as it was\n")
    sys.stderr.flush()
    os._exit(128 + signum)  # (no file is open and nothing is half done: nothing to clean up)


def script() -> NoReturn:
    """`smc-sim`: the signal handlers, then the command line (`cli.script`)."""
    for sig in _WORDS:
        signal.signal(sig, _early)
    from . import cli

    cli.script()
