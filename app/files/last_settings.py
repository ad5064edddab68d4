"""The last settings, kept in each driving page's browser (viser's localStorage), to restore later.

Whenever the settings in force change, a second later they are written, as a settings file's JSON
(`smc_core.settings_file`), into the localStorage of every page that may drive the run. A page that
opens later and holds settings other than the run's gets a "Restore my last settings" button in its
own panel: nothing is applied by itself (the run may be someone else's by then), and a watching
page is never offered one.
"""

from __future__ import annotations

import contextlib
import logging
import threading
from typing import TYPE_CHECKING

import viser

from smc_core import SmcError
from smc_core.settings_file import dumps, loads

from ..part import Frame, Part

if TYPE_CHECKING:
    from ..view_api import ViewApi

log = logging.getLogger(__name__)

KEY = "smc-lab-settings"
"""The localStorage key (viser adds a prefix of its own)."""
SETTLE = 1.0  # [s] settings unchanged this long are written
READ_TIMEOUT = 5.0  # [s] a page that does not answer by then is offered nothing


class LastSettings(Part):
    """Writes the settings in force to the driving pages; offers a returning page its own."""

    def __init__(self, view: ViewApi) -> None:
        self._view = view
        self._written: str | None = None
        self._changed_at = 0.0
        self._seen: object = None
        self._pending = False
        self._lock = threading.Lock()
        self.offers: dict[int, viser.GuiButtonHandle] = {}
        """Each page's Restore button, while it is offered (by client id)."""

    def _may_drive(self, client_id: int) -> bool:
        """Whether the page drives the run this view shows (a private run is its page's own)."""
        guard = self._view.guard
        return self._view.private_view or guard.may_drive is None or bool(guard.may_drive(client_id))

    def tick(self, now: float) -> None:
        """From the render loop: write the settings once they have settled."""
        applied = self._view.controls.applied
        if applied is not self._seen:
            self._seen, self._changed_at, self._pending = applied, now, True
            return
        if not self._pending or now - self._changed_at < SETTLE:
            return
        self._pending = False
        text = dumps(self._view.settings_files.current())
        if text == self._written:
            return
        self._written = text
        for client in self._view.server.get_clients().values():
            if self._may_drive(client.client_id):
                with contextlib.suppress(Exception):  # a page that just left
                    client.local_storage.set_item(KEY, text)

    def connected(self, client: viser.ClientHandle) -> None:
        """A page opened: ask it for the settings it holds (on a thread of its own: the answer may
        take a moment, or never come from a client that is not a browser)."""
        if self._may_drive(client.client_id):
            threading.Thread(
                target=self._offer, args=(client,), name="smc-last-settings", daemon=True
            ).start()

    def _offer(self, client: viser.ClientHandle) -> None:
        """Offer the page the settings it holds, if they differ from the run's."""
        try:
            text = client.local_storage.get_item(KEY, timeout=READ_TIMEOUT)
        except (RuntimeError, TimeoutError):
            return  # it left, or its browser keeps no storage
        if not text:
            return
        try:
            stored = loads(text)
        except SmcError:
            return  # from another version, say: nothing to offer
        if stored == self._view.settings_files.current():
            return
        button = client.gui.add_button(
            "Restore my last settings",
            icon=viser.Icon.HISTORY,
            order=-900.0,
            hint="the settings this browser last ran with (kept in its local storage)",
        )
        with self._lock:
            self.offers[client.client_id] = button

        def restore(event: viser.GuiEvent) -> None:
            if not self._may_drive(client.client_id):
                return
            try:
                self._view.settings_files.apply(stored)
            except SmcError as exc:
                client.add_notification("Settings not restored", str(exc), color="red", auto_close_seconds=8)
                return
            with self._lock:
                self.offers.pop(client.client_id, None)
            button.remove()
            client.add_notification("Settings restored", "your last settings run again", auto_close_seconds=4)

        button.on_click(restore)

    def left(self, client_id: int) -> None:
        with self._lock:
            self.offers.pop(client_id, None)

    def draw(self, frame: Frame) -> None:
        self.tick(frame.now)

    def client_connected(self, client: viser.ClientHandle) -> None:
        self.connected(client)

    def client_left(self, client_id: int) -> None:
        self.left(client_id)
