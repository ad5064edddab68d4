"""Notices on every page of a view: a divergence or an error in the run, and the commands the run
could not take (a kick, a push, a recording). A divergence's notice stays until the run recovers.
"""

from __future__ import annotations

import contextlib
import logging
from typing import Any

from smc_core.live import LiveRun, LiveSnapshot

from .part import Frame, Part

log = logging.getLogger(__name__)


class Notices(Part):
    """The run's events, as notifications on the pages of `server` (the render thread calls `update`)."""

    def __init__(self, server: Any, live: LiveRun) -> None:
        self.server, self.live = server, live
        self._alerts: list = []  # divergence notices on screen, taken down once the run recovers
        self._alerts_shown = False

    def update(self, snap: LiveSnapshot | None) -> None:
        """Tell every browser about a divergence or an error; take the notice down once recovered."""
        for ev in self.live.events():
            text = ev.message.rstrip(".")  # (the core names each controller by its label)
            stopped = ev.kind in ("diverged", "error")
            if stopped:
                both = snap is not None and len(snap.runs) > 1
                paused = "Both controllers are paused" if both else "The run is paused"
                text += f". {paused}: press Reset."
            for client in self.server.get_clients().values():
                try:
                    if stopped:
                        title = "Simulation diverged" if ev.kind == "diverged" else "Simulation error"
                        self._alerts.append(
                            client.add_notification(title, text, color="red", with_close_button=True)
                        )
                    else:  # a command the run could not take (a kick, a push, a recording)
                        client.add_notification("smc-lab", text + ".", auto_close_seconds=8)
                except Exception:  # a browser that just left
                    log.debug("notification to a closed client")
        if not self._alerts or snap is None:
            return
        if snap.status in ("diverged", "error"):
            self._alerts_shown = True  # the views now show the stop the notices are about
        elif self._alerts_shown and snap.status in ("running", "paused"):
            for alert in self._alerts:
                with contextlib.suppress(Exception):
                    alert.remove()
            self._alerts, self._alerts_shown = [], False

    def draw(self, frame: Frame) -> None:
        self.update(frame.snap)
