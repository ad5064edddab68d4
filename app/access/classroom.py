"""Classroom roles: served beyond this machine, one presenter drives and the other pages watch.

A page drives if it entered the presenter key (printed when the server starts) in its own key box,
or if it is on the server's own machine (a loopback address). Every other page watches: it sees the
run live, its controls are greyed out, and a line at the top of its panel says why. The downloads
(CSV, PNG, Record, Save settings) stay open to it: they change nothing on the server.

viser's control panel is one for all pages, so the greying is sent to each watching page alone (an
update of the controls' `disabled` on its own connection); `refresh()` greys controls made since
(another arm's sliders, say) and ones the server enabled again. The greying is a courtesy: the
refusal is the guard's, on the server, where a page cannot bypass it.
"""

from __future__ import annotations

import collections
import contextlib
import hmac
import ipaddress
import math
import secrets
import threading
import time
from collections.abc import Iterable
from typing import Any

import viser
from viser import _messages

from ..part import Frame, Part
from .guard import MessageGuard

WATCHING = (
    "**Watching**: the presenter drives this run, so your controls are greyed out. "
    "Enter the presenter key to drive."
)
DRIVING = "**Driving**: you change the run for every page."
MAX_TRIES = 5  # wrong keys a page may enter per TRY_PERIOD
MAX_ADDRESS_TRIES = 30  # ... and all the pages of one address
TRY_PERIOD = 60.0  # [s]
SANDBOXED = (
    "**Your own run**: what you change here changes nothing for anyone else. Enter the presenter key "
    "to drive the presenter's run instead."
)


def _disabled(handle: Any) -> bool:
    """Whether the server has this control disabled for every page."""
    return bool(getattr(handle._impl.props, "disabled", False))


def is_loopback(address: str) -> bool:
    """Whether a remote address is this machine's own (127.0.0.0/8, ::1, or IPv4 ones mapped to v6)."""
    try:
        ip = ipaddress.ip_address(address)
    except ValueError:
        return False
    mapped = getattr(ip, "ipv4_mapped", None)
    return bool((mapped or ip).is_loopback)


REFRESH_PERIOD = 1.0
"""How often the render loop greys out, on watching pages, the controls made since [s]."""


class Classroom(Part):
    """Who drives; installed on the guard (`MessageGuard.may_drive`)."""

    def __init__(
        self,
        server: viser.ViserServer,
        guard: MessageGuard,
        *,
        local_drives: bool = True,
        sandbox: bool = False,
    ) -> None:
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
        self._watchers: dict[int, viser.ClientHandle] = {}
        self.sandbox = sandbox
        """Whether a page that does not drive has a private run (`Sandbox`) rather than watching."""
        self.on_driver: list = []
        """Called with a page's ClientHandle when it becomes a driver (by the key)."""
        self._tries: dict[int | str, collections.deque[float]] = {}
        """The times of each page's (by id) and each address's tries in the last TRY_PERIOD."""
        self._last_tried: dict[int, str] = {}
        """Each page's last whole entry in its key box (the same one again is not another try)."""
        self._enabled: set[str] = set()
        self._known_commands: set[str] = set()
        """The shared inputs enabled on the server at the last `refresh()` (greyed on watchers)."""
        self._refreshed = -math.inf  # when draw() last refreshed [time.perf_counter()]
        guard.may_drive = self.may_drive
        if not sandbox:  # (a sandbox admits each page itself, before it builds the page's view)
            server.on_client_connect(self.admit)
        server.on_client_disconnect(self._left)

    def may_drive(self, client_id: int) -> bool:
        with self._lock:
            if client_id in self._drivers:
                return True
        return self.local_drives and is_loopback(self._guard.address(client_id))

    def admit(self, client: viser.ClientHandle, text: str | None = None) -> None:
        """A page that connected: one that does not drive gets the line saying why (`text`, or
        the mode's own) and the key box, and, watching, its shared controls greyed out."""
        if self.may_drive(client.client_id):
            return
        first = text or (SANDBOXED if self.sandbox else WATCHING)
        line = client.gui.add_markdown(first, order=-1000.0)
        box = client.gui.add_text("Presenter key", "", order=-999.0, hint="printed where the server started")

        def entered(_event: viser.GuiEvent) -> None:
            # The box sends every keystroke: only a whole key's length is a try, so that typing
            # it (or mending a typo) spends none of the page's tries on its first characters.
            typed = str(box.value).strip().lower()
            if len(typed) < len(self.key):
                return
            now = time.monotonic()
            # Each try is counted before it is compared (tries from many pages at once all count),
            # for the page (MAX_TRIES) and for its address (MAX_ADDRESS_TRIES: pages behind one
            # proxy share it, so one student guessing does not lock the others out).
            budgets = (
                (client.client_id, MAX_TRIES),
                (self._guard.address(client.client_id), MAX_ADDRESS_TRIES),
            )
            with self._lock:
                if client.client_id in self._drivers:
                    return  # it drives already (a second Enter in the box)
                if self._last_tried.get(client.client_id) == typed:
                    return  # the same entry again (its update seen twice): not a new guess
                self._last_tried[client.client_id] = typed
                counted = []
                for who, most in budgets:
                    tries = self._tries.setdefault(who, collections.deque())
                    while tries and now - tries[0] > TRY_PERIOD:
                        tries.popleft()
                    counted.append((tries, most))
                full = any(len(tries) >= most for tries, most in counted)
                if not full:
                    for tries, _ in counted:
                        tries.append(now)
            if full:  # 16.7 million keys: guessing takes too long at this pace
                line.content = first + f"  \n_Too many wrong keys: wait {TRY_PERIOD:.0f} s._"
                return
            if not hmac.compare_digest(typed, self.key):
                line.content = first + "  \n_That key is not the presenter's._"
                return
            with self._lock:
                for tries, _ in counted:  # the right key does not count against anyone
                    with contextlib.suppress(ValueError):
                        tries.remove(now)
            with self._lock:
                self._drivers.add(client.client_id)
                self._watchers.pop(client.client_id, None)
            line.content = DRIVING
            box.visible = False
            # Back to the server's own state of each control (some are disabled for everyone).
            for uuid, handle in self._inputs().items():
                send_to_page(client, uuid, {"disabled": _disabled(handle)})
            self._send_commands(client, self._commands(), False)
            for callback in self.on_driver:
                callback(client)
            if getattr(line._impl, "removed", False):  # a sandbox took its private view down
                client.gui.add_markdown(DRIVING, order=-1000.0)

        # Listened to before anything else is sent, and before it is listed: a key typed meanwhile
        # (a page sends as soon as the box shows) was lost when the callback came last.
        self._guard.open_inputs.add(box._impl.uuid)
        with self._lock:
            self._lines[client.client_id] = line
            self._watchers[client.client_id] = client
        box.on_update(entered)
        with self._lock:
            self.key_boxes[client.client_id] = box
        self._send_disabled(client, self._inputs(), True)
        self._send_commands(client, self._commands(), True)

    def refresh(self) -> None:
        """Grey out, on every watching page, the shared inputs made or enabled since the last call."""
        inputs = self._inputs()
        enabled = {uuid for uuid, handle in inputs.items() if not _disabled(handle)}
        fresh = {uuid: inputs[uuid] for uuid in enabled - self._enabled}
        self._enabled = enabled
        commands = set(self._commands())
        new_commands, self._known_commands = commands - self._known_commands, commands
        if not fresh and not new_commands:
            return
        with self._lock:
            watchers = list(self._watchers.values())
        for client in watchers:
            self._send_disabled(client, fresh, True)
            self._send_commands(client, new_commands, True)

    def watching(self) -> list[int]:
        """The ids of the pages that watch now."""
        with self._lock:
            return sorted(self._watchers)

    def _inputs(self) -> dict[str, Any]:
        """The shared panel's inputs (server.gui) that can be disabled, by uuid."""
        handles = dict(self._server.gui._gui_input_handle_from_uuid)
        return {
            uuid: h
            for uuid, h in handles.items()
            if not h._impl.removed
            and hasattr(h._impl.props, "disabled")  # button groups cannot
            and uuid not in self._guard.open_inputs  # the downloads: a watcher may take the run home
        }

    def _commands(self) -> list[str]:
        """The shared panel's commands (its hotkeys: space, N, R, K), by uuid."""
        return list(self._server.gui._command_handle_from_uuid)

    @staticmethod
    def _send_commands(client: viser.ClientHandle, commands: Iterable[str], disabled: bool) -> None:
        """Grey out (or back) the shared hotkeys for this page only."""
        for uuid in commands:
            with contextlib.suppress(Exception):  # a page that just left
                client._websock_connection.queue_message(
                    _messages.CommandUpdateMessage(uuid, {"disabled": disabled})
                )

    def _send_disabled(self, client: viser.ClientHandle, inputs: dict[str, Any], disabled: bool) -> None:
        for uuid in inputs:
            send_to_page(client, uuid, {"disabled": disabled})

    def _left(self, client: viser.ClientHandle) -> None:
        with self._lock:
            self._watchers.pop(client.client_id, None)
            self._drivers.discard(client.client_id)
            self._lines.pop(client.client_id, None)
            self._last_tried.pop(client.client_id, None)
            box = self.key_boxes.pop(client.client_id, None)
        if box is not None:
            self._guard.open_inputs.discard(box._impl.uuid)

    def draw(self, frame: Frame) -> None:
        """Once a second: grey out, on watching pages, the controls made since (`refresh`)."""
        if frame.now - self._refreshed >= REFRESH_PERIOD:
            self._refreshed = frame.now
            self.refresh()


def send_to_page(client: viser.ClientHandle, uuid: str, updates: dict) -> None:
    """An update of a control for this page only (viser 1.1: its own connection), as a shared
    control's greying, or a button group's, which viser's setter refuses."""
    with contextlib.suppress(Exception):  # a page that just left
        client._websock_connection.queue_message(_messages.GuiUpdateMessage(uuid, updates))
