"""Open recording: a recorded run back on the timeline, to replay (`smc_core.recording`).

It takes Record's zip, or a `smc-sim run` folder zipped (a page can upload one file, not a folder;
`python -m app --open DIR` opens a folder as it is). The recording's settings are applied as Load
settings applies a file (switching the arm if it is another), then its logs become the run, paused
at their end (the last row becomes the state the run goes on from): the timeline, the plots, the
phase plane and the readouts replay it, and Play goes on from its end. A file that cannot be read
is one message to the page that sent it, and the run is left as it was; if the run cannot take the
logs once their settings are applied (it changed meanwhile), every page is told and the settings stay.
"""

from __future__ import annotations

import logging
import threading
from typing import TYPE_CHECKING

import viser

from smc_core import SmcError
from smc_core.live import Open
from smc_core.live.commands import MAX_LIVE_STEPS
from smc_core.recording import Recording, read_recording

from ..part import Part
from . import worker as exports

if TYPE_CHECKING:
    from ..view_api import ViewApi

log = logging.getLogger(__name__)

MAX_RECORDING_STEPS = MAX_LIVE_STEPS
"""Longest recording opened here, in control steps: the dashboard's own longest run (20 s at
0.1 ms). A recording's settings say how much its CSVs may hold, so they are checked first."""
_OPENING = threading.BoundedSemaphore(1)  # one recording read at a time, over all pages


class Recordings(Part):
    """The Open recording button (in the Export folder)."""

    def __init__(self, view: ViewApi) -> None:
        self._view = view
        self.button = view.server.gui.add_upload_button(
            "Open recording",
            icon=viser.Icon.FOLDER_OPEN,
            mime_type="application/zip",
            hint="Record's zip, or a zipped smc-sim run folder: replay it on the timeline",
        )
        view.guard.upload_caps[self.button._impl.uuid] = view.guard.limits.recording_cap
        self.button.on_upload(self._uploaded)

    @staticmethod
    def read(content: bytes, name: str) -> Recording:
        """The uploaded zip, read and checked in the export worker process (`exports`): the largest
        recording this takes (three 200 000-step CSVs) parses for seconds, and in the server held
        the live run's interpreter that long and left half a gigabyte of parsing behind."""
        return exports.build(read_recording, content, name, max_steps=MAX_RECORDING_STEPS)

    def open(self, recording: Recording) -> None:
        """Apply the recording's settings, then replay its logs; ConfigError (nothing changed) if
        this dashboard cannot show its settings."""
        self._view.settings_files.apply(recording.settings)
        logs = tuple(recording.logs.values())
        self._view.live.submit(Open(recording.settings.config, logs, recording.source))

    def _uploaded(self, event: viser.GuiEvent) -> None:
        client = event.client
        uploaded = self.button.value
        if not _OPENING.acquire(blocking=False):
            if client is not None:
                text = "another recording is being read; try again in a moment"
                client.add_notification("Recording not opened", text, color="red", auto_close_seconds=6)
            return
        try:
            self.open(self.read(uploaded.content, uploaded.name))
        except Exception as exc:  # SmcError says why; anything else is a fault here, logged
            if not isinstance(exc, SmcError):
                log.exception("recording %r", uploaded.name)
            log.info("recording %r refused: %s", uploaded.name, exc)
            if client is not None:
                why = (
                    str(exc) if isinstance(exc, SmcError) else f"it could not be read ({type(exc).__name__})"
                )
                client.add_notification("Recording not opened", why, color="red", auto_close_seconds=10)
            return
        finally:
            _OPENING.release()
        if client is not None:
            text = f"{uploaded.name}: scrub the timeline"
            client.add_notification("Recording opened", text, auto_close_seconds=5)

    def close(self) -> None:
        """The view is closing: its upload cap goes with its button."""
        self._view.guard.upload_caps.pop(self.button._impl.uuid, None)
