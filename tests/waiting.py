"""Polling for tests of threads and servers: wait until a condition holds, or fail saying which."""

from __future__ import annotations

import os
import time

import pytest

WAIT_SCALE = float(os.environ.get("SMC_LAB_WAIT_SCALE", "3"))
"""Every wait's timeout is this many times the one a test names: the named timeout is what the wait
takes on an idle machine with room to spare, and a loaded one (CI, load average 5-11 on 2 cores)
needs more. A wait ends as soon as its condition holds, so a green run costs no more; only a
failing one waits longer before it says why. Set SMC_LAB_WAIT_SCALE=1 for quick failures."""


def scaled(timeout: float) -> float:
    """A test's timeout [s], scaled by WAIT_SCALE."""
    return timeout * WAIT_SCALE


def wait_for(predicate, timeout: float = 20.0, what=""):
    """Poll until predicate() is truthy; return its value (fail the test on timeout, scaled).

    `what` names the condition in the failure: a string, or a function that says it at that moment
    (the state the test saw when it gave up)."""
    timeout = scaled(timeout)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.01)
    said = what() if callable(what) else what
    pytest.fail(f"{said or 'condition'} not met within {timeout} s")
