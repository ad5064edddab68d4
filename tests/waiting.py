"""Polling for tests of threads and servers: wait until a condition holds, or fail saying which."""

from __future__ import annotations

import time

import pytest


def wait_for(predicate, timeout: float = 20.0, what: str = ""):
    """Poll until predicate() is truthy; return its value (fail the test on timeout)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.01)
    pytest.fail(f"{what or 'condition'} not met within {timeout} s")
