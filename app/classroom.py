"""Classroom roles: served beyond this machine, one presenter drives and the other pages watch.

A page drives if it entered the presenter key (printed when the server starts) in its own key box,
or if it is on the server's own machine (a loopback address). Every other page watches: it sees the
run live, but the guard refuses its changes (a moved slider snaps back), and a line at the top of its
panel says why. viser's control panel is one for all pages, so a watcher's controls are not greyed
out; the refusal is on the server, where it cannot be bypassed.
"""

from __future__ import annotations

import hmac
import ipaddress
import secrets
import threading

import viser

from .guard import MessageGuard

WATCHING = (
    "**Watching**: the presenter drives this run; your controls change nothing here. "
    "Enter the presenter key to drive."
)
DRIVING = "**Driving**: you change the run for every page."


def is_loopback(address: str) -> bool:
    """Whether a remote address is this machine's own (127.0.0.0/8, ::1, or IPv4 ones mapped to v6)."""
    try:
        ip = ipaddress.ip_address(address)
    except ValueError:
        return False
    mapped = getattr(ip, "ipv4_mapped", None)
    return bool((mapped or ip).is_loopback)


class Classroom:
    """Who drives; installed on the guard (`MessageGuard.may_drive`)."""

    def __init__(self, server: viser.ViserServer, guard: MessageGuard, *, local_drives: bool = True) -> None:
        self._server = server
        self._guard = guard
        self.local_drives = local_drives
        """Whether a page on this machine drives without the key."""
        self.key = secrets.token_hex(3)
        """The presenter key (6 hex digits), printed at start."""
        self._lock = threading.Lock()
        self._drivers: set[int] = set()
        self.key_boxes: dict[int, viser.GuiInputHandle] = {}
        """Each watching page's key box (by client id), for tests."""
        self._lines: dict[int, viser.GuiMarkdownHandle] = {}
        guard.may_drive = self.may_drive
        server.on_client_connect(self._connected)
        server.on_client_disconnect(self._left)

    def may_drive(self, client_id: int) -> bool:
        with self._lock:
            if client_id in self._drivers:
                return True
        return self.local_drives and is_loopback(self._guard.address(client_id))

    def _connected(self, client: viser.ClientHandle) -> None:
        if self.may_drive(client.client_id):
            return
        line = client.gui.add_markdown(WATCHING, order=-1000.0)
        box = client.gui.add_text("Presenter key", "", order=-999.0, hint="printed where the server started")
        with self._lock:
            self._lines[client.client_id] = line
            self.key_boxes[client.client_id] = box
        self._guard.open_inputs.add(box._impl.uuid)

        def entered(_event: viser.GuiEvent) -> None:
            if not hmac.compare_digest(str(box.value).strip().lower(), self.key):
                line.content = WATCHING + "  \n_That key is not the presenter's._"
                return
            with self._lock:
                self._drivers.add(client.client_id)
            line.content = DRIVING
            box.visible = False

        box.on_update(entered)

    def _left(self, client: viser.ClientHandle) -> None:
        with self._lock:
            self._drivers.discard(client.client_id)
            self._lines.pop(client.client_id, None)
            box = self.key_boxes.pop(client.client_id, None)
        if box is not None:
            self._guard.open_inputs.discard(box._impl.uuid)
