"""The message boundary: a browser can do only what the page's controls allow.

viser 1.1's server trusts what a client sends: `_handle_gui_updates` casts the value with
`type(current)(new)` and then sets *any* attribute the message names (`update_cb`, `removed`,
`sync_cb`, ...), without checking min/max or options, and `_handle_file_transfer_start` takes any
input's uuid as an upload target. Its websocket also accepts any `Origin` and any `Host`, so a web
page open in the user's own browser can reach a server bound to 127.0.0.1.

`MessageGuard.install(server)` puts one check in front of viser's dispatcher (the websocket server's
`_handle_incoming_message`, a single, version-checked hook; no viser code is copied):

- `GuiUpdateMessage`: only `value`, only on an input that exists, is visible and enabled, of the
  input's type; numbers finite and **clamped** to the input's min/max (as the browser's own widget
  would), integers rounded; a dropdown's or button group's value one of its options; a checkbox a
  bool; a button only `True`; text at most `MAX_TEXT` characters. Progress bars, upload buttons and
  unknown inputs take no value from a client. A clamped value is echoed back so that the sender's
  widget shows the value in force.
- uploads: only to an upload button, at most `upload_cap` bytes (`recording_cap` for a
  recording), finished within `upload_timeout` seconds, parts consistent with the declared size;
  anything else is dropped with its buffers.
- form messages for forms that do not exist are dropped; camera and drag (push) messages must hold
  finite numbers, and a drag a known phase, button and modifier;
  requests to open or close viser's public share tunnel are refused (the Share button is hidden).
- the same check runs on the server's handlers and on each connection's own; a client frame is at
  most `max_frame` bytes (viser would decode up to 50 MiB before any check).
- the websocket handshake: its `Origin` and `Host` (`checks.check_handshake`).

A refused message changes nothing on the server; it is logged in one line (at most `refusals.LOG_BURST`
lines per remote address per `LOG_PERIOD` seconds, then a count), the sender's widget is reset to the
value in force, and the sender gets one notification per `LOG_PERIOD`. A connection whose handshake
is refused is marked before its close is awaited, so that frames it sent meanwhile are dropped too.
Written against viser 1.1.x; `install` refuses other versions rather than run unguarded.
"""

from __future__ import annotations

import logging
import threading
from typing import Any

import viser
from viser import _messages

from .checks import (
    MAX_TEXT,
    GuardLimits,
    Refused,
    check_camera,
    check_drag,
    check_handshake,
    local_names,
    one_line_exception,
    quiet_websockets_logs,
    sanitize,
)
from .refusals import Refusals
from .uploads import UploadGate

__all__ = ["MAX_TEXT", "GuardLimits", "MessageGuard", "Refused", "check_handshake", "sanitize"]

log = logging.getLogger(__name__)

SUPPORTED_VISER = "1.1."
MAX_VERDICTS = 256  # verdicts kept between a message's two dispatch paths (normally one at a time)


class MessageGuard:
    """The check in front of viser's message dispatcher; see the module docstring."""

    def __init__(self, server: viser.ViserServer, limits: GuardLimits) -> None:
        self._server = server
        self.limits = limits
        self._names = local_names() | {server.get_host().lower()}
        self._lock = threading.Lock()
        self._refusals = Refusals()
        self._uploads = UploadGate(server, limits, self._input, self._own_gui)
        self.upload_caps = self._uploads.caps
        """Upload buttons (uuids) that take more than `limits.upload_cap` (Open recording), in bytes."""
        self._address: dict[int, str] = {}  # client id -> remote address
        self._refused_clients: set[int] = set()
        self.may_drive: Any = None
        """Classroom mode: a callable (client id) -> bool; a client it says no to only watches: its
        changes to the run (inputs, drags, uploads) are refused, except on `open_inputs`."""
        self.open_inputs: set[str] = set()
        """Inputs (uuids) a watching client may still use (its presenter-key box)."""
        self.read_only: set[int] = set()
        """Watching pages whose own view (client.gui) is of a run they may not change (a page beyond
        --sandbox N views the presenter's run): their own controls are refused as shared ones are."""
        self._verdicts: dict[int, tuple[_messages.Message, _messages.Message | None]] = {}
        """The check's verdict on each message between its two dispatch paths (see `_wrap`)."""

    @classmethod
    def install(cls, server: viser.ViserServer, limits: GuardLimits | None = None) -> MessageGuard:
        """Guard `server`'s incoming messages and handshakes; raises RuntimeError on another viser."""
        ws = getattr(server, "_websock_server", None)
        hooks = ("_handle_incoming_message", "_client_connect_cb", "_live_connections")
        if (
            not viser.__version__.startswith(SUPPORTED_VISER)
            or ws is None
            or not all(hasattr(ws, h) for h in hooks)
        ):
            raise RuntimeError(
                f"smc-lab's message guard is written for viser {SUPPORTED_VISER}x; this is viser "
                f"{viser.__version__}: install viser>=1.1,<1.2"
            )
        guard = cls(server, limits or GuardLimits())
        ws._handle_incoming_message = guard._wrap(ws._handle_incoming_message)

        async def on_connect(conn: Any) -> None:
            connection = ws._live_connections.get(conn.client_id)
            if connection is None:
                return
            # viser hands each message to the server's handlers and to this connection's own: both
            # go through the check.
            conn._handle_incoming_message = guard._wrap(conn._handle_incoming_message, connection=True)
            connection.protocol.max_message_size = guard.limits.max_frame
            address = connection.remote_address[0] if connection.remote_address else "?"
            guard._address[conn.client_id] = address
            try:
                why = check_handshake(connection.request.headers, guard.limits, guard._names)
            except Exception as exc:  # several Host or Origin headers, say
                why = f"malformed handshake ({type(exc).__name__})"
            if why is not None:
                # Refused before the close is awaited: frames already on their way are dropped too.
                guard._refused_clients.add(conn.client_id)
                guard._log(address, "refused a websocket from %s: %s", address, why)
                await connection.close(1008, why[:120])

        ws._client_connect_cb.insert(0, on_connect)  # before viser's own: nothing is sent or read
        ws.on_client_disconnect(lambda conn: guard._forget(conn.client_id))
        loop = server.get_event_loop()
        loop.call_soon_threadsafe(loop.set_exception_handler, one_line_exception)
        quiet_websockets_logs()
        return guard

    def _wrap(self, dispatch, *, connection: bool = False):
        """`dispatch` behind the check. viser gives every message to the server's handlers and then
        to the connection's own (the camera's, and the page's own GUI and scene: client.gui, a
        sandbox's view), as two tasks scheduled in that order, each with the same message object.
        The check runs once, on the first path; the second dispatches the same verdict (the
        checked message, or nothing), so that nothing is refused or counted twice and a page's
        own controls get the whole check too."""

        async def guarded(client_id: int, message: _messages.Message) -> None:
            if connection:
                checked = self._verdict(client_id, message)
            else:
                checked = self.check(client_id, message)
                self._verdicts[id(message)] = (message, checked)
                while len(self._verdicts) > MAX_VERDICTS:  # (one whose connection path never ran)
                    self._verdicts.pop(next(iter(self._verdicts)))
            if checked is not None:
                await dispatch(client_id, checked)

        return guarded

    def _verdict(self, client_id: int, message: _messages.Message) -> _messages.Message | None:
        """The server path's verdict on this very message, for the connection's own handlers."""
        entry = self._verdicts.pop(id(message), None)
        if entry is not None and entry[0] is message:
            return entry[1]
        return self.check(client_id, message)  # (not seen on the server path: check it here)

    # The check itself ------------------------------------------------------------------------
    def check(self, client_id: int, message: _messages.Message) -> _messages.Message | None:
        """The message to dispatch (maybe with a clamped value), or None if it is refused."""
        if client_id in self._refused_clients:
            return None  # its handshake was refused: nothing it sent counts
        try:
            if isinstance(message, (_messages.ShareUrlRequest, _messages.ShareUrlDisconnect)):
                raise Refused("sharing through viser's public tunnel is off")
            if isinstance(message, _messages.ViewerCameraMessage):
                try:
                    check_camera(message)
                except Refused:
                    raise
                except Exception:
                    raise Refused("malformed camera") from None
                return message
            watching = self.may_drive is not None and not self.may_drive(client_id)
            if watching and (
                self._shared(message) or (client_id in self.read_only and acts(message, self.open_inputs))
            ):
                if isinstance(message, _messages.GuiUpdateMessage):
                    self._echo_to(client_id, message.uuid)  # its widget shows the value in force again
                raise Refused("watching: the presenter drives this run (enter the presenter key to drive)")
            if isinstance(message, _messages.GuiUpdateMessage):
                return self._check_update(client_id, message)
            if isinstance(message, _messages.SceneNodeDragMessage):
                check_drag(message)
            if isinstance(message, _messages.FileTransferStartUpload):
                return self._uploads.start(client_id, message)
            if isinstance(message, _messages.FileTransferPart):
                return self._uploads.part(client_id, message)
            if isinstance(message, (_messages.GuiFormSubmitMessage, _messages.GuiFormDirtyMessage)):
                handle = self._server.gui._container_handle_from_uuid.get(message.uuid)
                if not isinstance(handle, viser.GuiFormHandle):
                    raise Refused("no such form")
            return message
        except Refused as exc:
            upload = isinstance(message, _messages.FileTransferStartUpload)
            if isinstance(message, _messages.FileTransferStartUpload):  # (the gate tells the page)
                self._uploads.close_on_page(client_id, message)
            # A click on a control that was just disabled (Cancel before the page knew) is not an
            # attack: logged, but nobody is told off.
            quiet = upload or any(w in str(exc) for w in ("disabled", "watching"))
            self._refuse(client_id, message, str(exc), tell=not quiet)
            return None
        except Exception as exc:  # a message shaped unlike any control's (wrong field types)
            self._refuse(client_id, message, f"malformed ({type(exc).__name__})")
            return None

    def _shared(self, message: _messages.Message) -> bool:
        """Whether a message acts on what every page shares (the server's GUI and scene), which a
        watching page may not change; a page's own controls (client.gui, client.scene: a
        sandbox's private run, the key box) are its to use."""
        gui = self._server.gui
        if isinstance(message, (_messages.GuiUpdateMessage, _messages.GuiButtonHoldMessage)):
            return message.uuid in gui._gui_input_handle_from_uuid and message.uuid not in self.open_inputs
        if isinstance(message, _messages.CommandTriggerMessage):  # a hotkey (space, N, R, K)
            return message.uuid in gui._command_handle_from_uuid
        if isinstance(message, _messages.SceneNodeDragMessage):
            return message.name in self._server.scene._handle_from_node_name
        if isinstance(message, _messages.FileTransferStartUpload):
            return message.source_component_uuid in gui._gui_input_handle_from_uuid
        if isinstance(message, _messages.GuiFormSubmitMessage):
            return message.uuid in gui._container_handle_from_uuid
        return False  # (an upload's parts follow its start, checked above)

    def _own_gui(self, client_id: int) -> Any:
        """The page's own GUI (client.gui), or None if it left."""
        client = self._server.get_clients().get(client_id)
        return client.gui if client is not None else None

    def _input(self, client_id: int, uuid: str) -> Any:
        """The input a page's message names: a shared one (server.gui), else one of the page's own
        (client.gui: a sandbox's view, its key box); None if neither has it."""
        handle = self._server.gui._gui_input_handle_from_uuid.get(uuid)
        own = self._own_gui(client_id) if handle is None else None
        return own._gui_input_handle_from_uuid.get(uuid) if own is not None else handle

    def _check_update(self, client_id: int, message: _messages.GuiUpdateMessage) -> _messages.Message:
        handle = self._input(client_id, message.uuid)
        if handle is None or handle._impl.removed:
            raise Refused("no such control")
        try:
            value = sanitize(handle, message.updates)
        except Refused:
            self._echo(handle, client_id)  # the sender's widget goes back to the value in force
            raise
        raw = message.updates["value"]
        if isinstance(handle, viser.GuiNumberHandle):
            pass  # a number box sends every keystroke ("1" on the way to "12"): it clamps on blur itself
        elif value != raw or type(value) is not type(raw):
            # Clamped or rounded: the others get the new value from viser; the sender must see it too.
            self._server.get_event_loop().call_soon(self._echo, handle, client_id)
        return _messages.GuiUpdateMessage(message.uuid, {"value": value})

    def _forget(self, client_id: int) -> None:
        self._uploads.forget(client_id)
        self._refusals.forget(client_id)
        with self._lock:
            self._address.pop(client_id, None)
            self._refused_clients.discard(client_id)

    # Telling people ----------------------------------------------------------------------------
    def _echo(self, handle: Any, client_id: int) -> None:
        """Send the value in force to the browsers that show the control (the sender's widget
        snaps back to it): every one for a shared control, the sender alone for its own."""
        if handle._impl.removed:
            return
        update = _messages.GuiUpdateMessage(handle._impl.uuid, {"value": handle._impl.value})
        if handle._impl.uuid in self._server.gui._gui_input_handle_from_uuid:
            self._server._websock_server.queue_message(update)
            return
        client = self._server.get_clients().get(client_id)
        if client is not None:
            client._websock_connection.queue_message(update)

    def _echo_to(self, client_id: int, uuid: str) -> None:
        """Send the value in force of an input (shared, or the page's own) to one browser, after its
        change was refused."""
        handle = self._input(client_id, uuid)
        client = self._server.get_clients().get(client_id)
        if handle is None or handle._impl.removed or client is None:
            return
        update = _messages.GuiUpdateMessage(uuid, {"value": handle._impl.value})
        self._server.get_event_loop().call_soon(client._websock_connection.queue_message, update)

    def address(self, client_id: int) -> str:
        """The remote address a client connected from ("?" if unknown)."""
        return self._address.get(client_id, "?")

    def _log(self, address: str, text: str, *args: Any) -> None:
        self._refusals.log(address, text, *args)

    def _refuse(self, client_id: int, message: _messages.Message, why: str, *, tell: bool = True) -> None:
        address = self.address(client_id)
        self._refusals.refuse(
            self._server.get_clients().get(client_id), client_id, address, type(message).__name__, why, tell
        )

    @property
    def uploads_in_flight(self) -> int:
        """Uploads started and neither finished nor dropped yet."""
        return len(self._uploads)

    @property
    def refused(self) -> int:
        """Messages refused so far (for tests and the log)."""
        return self._refusals.count


def acts(message: _messages.Message, open_inputs: set[str]) -> bool:
    """Whether a message changes anything, on any GUI or scene (the zoom, key and download
    boxes, `open_inputs`, do not)."""
    if isinstance(message, (_messages.GuiUpdateMessage, _messages.GuiButtonHoldMessage)):
        return message.uuid not in open_inputs
    changes = (
        _messages.CommandTriggerMessage,
        _messages.SceneNodeDragMessage,
        _messages.FileTransferStartUpload,
        _messages.GuiFormSubmitMessage,
    )
    return isinstance(message, changes)
