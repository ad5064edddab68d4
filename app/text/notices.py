"""Notices on every page of a view: a divergence or an error in the run, the commands the run
could not take (a kick, a push, a recording), and a run that cannot keep its speed. A divergence's
notice stays until the run recovers; the pace's, until the run keeps up again.
"""

from __future__ import annotations

import contextlib
import logging
import math
from typing import Any

from smc_core.live import LiveSnapshot, Run

from ..part import Frame, Part

log = logging.getLogger(__name__)

BEHIND = 0.97
"""A run that goes slower than this share of its speed (the real-time factor against the Speed
menu's) for BEHIND_SECONDS is behind, and its pages are told; at 0.99 of it again, it keeps up."""
BEHIND_SECONDS = 3.0
BEHIND_TEXT = (
    "This server cannot keep the run at {speed:g}× real time: it goes at {rtf:.2f}×. Its cores are "
    "busy (with private runs, each takes its share): the plots' time runs slower than the clock."
)


class Notices(Part):
    """The run's events, as notifications on the pages of `server` (the render thread calls `update`)."""

    def __init__(self, server: Any, live: Run) -> None:
        self.server, self.live = server, live
        self._alerts: list = []  # divergence notices on screen, taken down once the run recovers
        self._alerts_shown = False
        self._slow_since: float | None = None  # when the run fell behind its speed
        self._behind: dict[int, Any] = {}  # the pace notice on each page, while the run is behind
        self._behind_text = ""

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
        self.pace(frame.snap, frame.now)

    def pace(self, snap: LiveSnapshot | None, now: float) -> None:
        """Tell the pages when the run has been behind its speed for BEHIND_SECONDS, and take the
        notice down once it keeps up (or stops, or runs as fast as possible)."""
        speed = snap.settings.speed if snap is not None else math.nan
        rtf = snap.rtf if snap is not None else math.nan
        timed = snap is not None and snap.status == "running" and math.isfinite(speed) and rtf > 0
        if timed and rtf < BEHIND * speed:
            if self._slow_since is None:
                self._slow_since = now
            if now - self._slow_since >= BEHIND_SECONDS and not self._behind:
                self._behind_text = BEHIND_TEXT.format(speed=speed, rtf=rtf)
                for client in self.server.get_clients().values():
                    self._tell_behind(client)
            return
        self._slow_since = None
        if self._behind and (not timed or rtf >= 0.99 * speed):
            for note in self._behind.values():
                with contextlib.suppress(Exception):
                    note.remove()
            self._behind = {}

    def _tell_behind(self, client: Any) -> None:
        try:
            self._behind[client.client_id] = client.add_notification(
                "Slower than real time", self._behind_text, color="yellow", with_close_button=True
            )
        except Exception:  # a browser that just left
            log.debug("notification to a closed client")

    def client_connected(self, client: Any) -> None:
        if self._behind:  # (a page that joins while the run is behind is told too)
            self._tell_behind(client)

    def client_left(self, client_id: int) -> None:
        self._behind.pop(client_id, None)
