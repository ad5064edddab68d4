"""Telling people about a refused message: one log line (at most `LOG_BURST` per remote address per
`LOG_PERIOD` seconds, then a count) and one notification to the sender per `LOG_PERIOD`."""

from __future__ import annotations

import logging
import math
import threading
import time
from typing import Any

log = logging.getLogger(__name__.rpartition(".")[0] + ".guard")  # (the guard's log, installed or not)

LOG_BURST = 5  # refusal lines per client per period; the rest are counted
LOG_PERIOD = 10.0  # [s]


class Refusals:
    """The guard's refusals: counted, logged within bounds, told to their sender."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._log_window: dict[str, tuple[float, int, int]] = {}  # address -> (start, logged, suppressed)
        self._notified: dict[int, float] = {}  # client id -> when it was last told [time.monotonic()]
        self.count = 0
        """Messages refused so far."""

    def log(self, address: str, text: str, *args: Any) -> None:
        """One warning line, at most LOG_BURST per remote address per LOG_PERIOD (then a count)."""
        now = time.monotonic()
        with self._lock:
            start, logged, suppressed = self._log_window.get(address, (now, 0, 0))
            if now - start > LOG_PERIOD:
                if suppressed:
                    log.warning("%s: %d more refusals not logged", address, suppressed)
                start, logged, suppressed = now, 0, 0
            if logged < LOG_BURST:
                log.warning(text, *args)
                logged += 1
            else:
                suppressed += 1
            self._log_window[address] = (start, logged, suppressed)

    def refuse(self, client: Any, client_id: int, address: str, kind: str, why: str, tell: bool) -> None:
        """Count and log a refused message of type `kind`; tell its sender `client` (if `tell` and it
        was not told within LOG_PERIOD)."""
        self.count += 1
        self.log(address, "refused %s from client %d (%s): %s", kind, client_id, address, why)
        now = time.monotonic()
        with self._lock:
            notify = tell and now - self._notified.get(client_id, -math.inf) > LOG_PERIOD
            if notify:
                self._notified[client_id] = now
        if notify and client is not None:
            client.add_notification("Change refused", why[:200], color="red", auto_close_seconds=6.0)

    def forget(self, client_id: int) -> None:
        """A page left."""
        with self._lock:
            self._notified.pop(client_id, None)
