"""The guard's check of uploads: only to an upload button, at most its cap in bytes, at most two at a
time per page, parts consistent with the declared size, finished within the timeout; anything
else is dropped with its buffers (viser would keep assembling them). An upload refused at its
start ends on its page with a notice of its own, whatever the page was told of other refusals
(the guard tells a page of its refusals once per `refusals.LOG_PERIOD`: a file refused within it
would seem to upload and then do nothing)."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any

import viser
from viser import _messages

from .checks import GuardLimits, Refused, Upload

log = logging.getLogger(__name__.rpartition(".")[0] + ".guard")  # (the guard's log, installed or not)

CLOSED_KEPT = 2
"""Uploads refused at their start whose parts are still expected, per page (dropped unlogged)."""
ID_CHARS = 64
"""The longest transfer or button id answered (viser's are uuid4s, 36 characters): a longer one is
neither kept nor sent back."""
NAME_CHARS = 80
"""The most of a refused file's name its notice repeats (the page chose the name)."""
NOTICE_SECONDS = 6.0
"""How long a refused upload's notice stays on its page [s]."""
NOTICES_KEPT = 3
"""A page's refused uploads' notices the server keeps (viser keeps each until it is removed): an
older one, or one past NOTICE_SECONDS (closed on the page), is removed as the next comes."""


class UploadGate:
    """Uploads in flight on `server`. `input(client_id, uuid)` finds the input a message names;
    `own_gui(client_id)` a page's own GUI (None if it left)."""

    def __init__(
        self,
        server: viser.ViserServer,
        limits: GuardLimits,
        input: Callable[[int, str], Any],
        own_gui: Callable[[int], Any],
    ) -> None:
        self._server, self._limits, self._input, self._own_gui = server, limits, input, own_gui
        self._uploads: dict[str, Upload] = {}
        self._lock = threading.Lock()
        self._closed: dict[str, tuple[int, int]] = {}  # transfer uuid -> (client id, parts still due)
        self.caps: dict[str, int] = {}
        """Upload buttons (uuids) that take more than `limits.upload_cap` (Open recording), in bytes."""
        self._notices: dict[int, list[tuple[float, viser.NotificationHandle]]] = {}
        """Each page's refused uploads' notices, oldest first, with when each was shown [time.monotonic()]."""
        self._refusal = threading.local()  # (the start this thread refused last, and why)

    def start(self, client_id: int, message: _messages.FileTransferStartUpload):
        """The start of an upload, if it may begin; Refused otherwise."""
        try:
            return self._start(client_id, message)
        except Refused as exc:
            self._refusal.last = (message, str(exc))  # (for its notice: `close_on_page`)
            raise

    def _start(self, client_id: int, message: _messages.FileTransferStartUpload):
        uuid = message.source_component_uuid
        handle = self._input(client_id, uuid)
        if not isinstance(handle, viser.GuiUploadButtonHandle) or handle._impl.removed:
            raise Refused("uploads go only to an upload button")
        props = handle._impl.props
        if getattr(props, "disabled", False) or not getattr(props, "visible", True):
            raise Refused("the upload button is disabled")
        size, parts = message.size_bytes, message.part_count
        cap = self.caps.get(message.source_component_uuid, self._limits.upload_cap)
        if not (isinstance(size, int) and isinstance(parts, int)) or not 0 <= size <= cap:
            sized = isinstance(size, int) and size >= 0
            exact = sized and _size(size) == _size(cap)  # (just over: "2.1 MB; this file is 2.1 MB")
            most = f"{cap:,} bytes" if exact else _size(cap)
            if not sized:
                what = f"it declared {size!r} bytes"
            else:
                what = f"this file is {size:,} bytes" if exact else f"this file is {_size(size)}"
            label = getattr(handle, "label", "") or "this upload"  # ("Load settings": not a recording)
            raise Refused(f"{label} takes files of up to {most}; {what}")
        if parts < 0 or parts > max(1, size) or (size > 0) != (parts > 0):
            raise Refused(f"{parts} parts cannot carry {size} bytes")
        with self._lock:
            self._drop_expired()
            if sum(1 for u in self._uploads.values() if u.client_id == client_id) >= 2:
                raise Refused("at most two uploads at a time")
            self._uploads[message.transfer_uuid] = Upload(
                client_id, size, time.monotonic() + self._limits.upload_timeout
            )
        self._server.get_event_loop().call_later(
            self._limits.upload_timeout + 0.1, self._expire, message.transfer_uuid
        )
        return message

    def part(self, client_id: int, message: _messages.FileTransferPart):
        """One part of an upload in flight; Refused (and the upload dropped) if it does not fit."""
        with self._lock:
            upload = self._uploads.get(message.transfer_uuid)
            closed = self._closed.get(message.transfer_uuid)
            if upload is None and closed is not None and closed[0] == client_id:
                # A part of an upload refused at its start: the page sends them all anyway.
                if closed[1] <= 1:
                    del self._closed[message.transfer_uuid]
                else:
                    self._closed[message.transfer_uuid] = (client_id, closed[1] - 1)
                return None
            if upload is None or upload.client_id != client_id:
                raise Refused("no such upload")
            upload.received += len(message.content)
            if upload.received > upload.size:
                self._drop(message.transfer_uuid)
                raise Refused("more bytes than the upload declared")
            if upload.received == upload.size:
                del self._uploads[message.transfer_uuid]  # viser finishes it with this part
        return message

    def close_on_page(self, client_id: int, message: _messages.FileTransferStartUpload) -> None:
        """After its start was refused: the page's upload ends there. viser's page shows an
        "Uploading" toast and keeps the button disabled until the server acknowledges every byte;
        it is told the upload is over (an acknowledgement of all it declared) and the toast goes
        (viser names it "upload-" + the transfer's uuid), so the button takes another file; a
        notice says the file was not loaded, and why (`start`'s refusal; the guard's own, a
        watching page's, is not known here). An id longer than ID_CHARS gets the notice alone."""
        last = getattr(self._refusal, "last", None)
        self._refusal.last = None
        why = last[1] if last is not None and last[0] is message else None
        client = self._server.get_clients().get(client_id)
        if client is None:
            return
        name = message.filename if isinstance(message.filename, str) and message.filename else "the file"
        if len(name) > NAME_CHARS:
            name = name[: NAME_CHARS - 1] + "…"
        text = f"{name} was not loaded" + (f": {why[:200]}" if why else ".")
        ids = (message.transfer_uuid, message.source_component_uuid)
        ending: list[_messages.Message] = []
        if all(isinstance(x, str) and len(x) <= ID_CHARS for x in ids):  # (else: not answered)
            if isinstance(message.part_count, int) and message.part_count > 0:
                with self._lock:  # (its parts are dropped unseen; a page's last few are remembered)
                    self._closed[message.transfer_uuid] = (client_id, message.part_count)
                    own = [t for t, (c, _) in self._closed.items() if c == client_id]
                    for tid in own[:-CLOSED_KEPT]:
                        del self._closed[tid]
            size = message.size_bytes if isinstance(message.size_bytes, int) and message.size_bytes > 0 else 1
            ending = [
                _messages.FileTransferPartAck(
                    message.source_component_uuid, message.transfer_uuid, size, size
                ),
                _messages.RemoveNotificationMessage("upload-" + message.transfer_uuid),
            ]
        connection = client._websock_connection

        def send() -> None:  # (in one batch: the toast goes before the page redraws it as done)
            for ended in ending:
                connection.queue_message(ended)
            self._tell(client, text)

        self._server.get_event_loop().call_soon(send)

    def _tell(self, client: viser.ClientHandle, text: str) -> None:
        """(The event loop) The page's notice of its refused upload; the notices it keeps are at most
        NOTICES_KEPT, none past NOTICE_SECONDS (a page that sends many refused starts holds a few
        on the server, not one each)."""
        if client.client_id not in self._server.get_clients():
            return  # (it left meanwhile)
        notice = client.add_notification(
            "Upload refused", text, color="red", auto_close_seconds=NOTICE_SECONDS
        )
        now = time.monotonic()
        with self._lock:
            kept = self._notices.setdefault(client.client_id, [])
            kept.append((now, notice))
            # (oldest first: the ones shown too long ago, and those beyond the few kept, lead)
            past = sum(1 for shown, _ in kept[:-1] if now - shown > NOTICE_SECONDS)
            drop = max(past, len(kept) - NOTICES_KEPT)
            done, kept[:] = kept[:drop], kept[drop:]
        for _, old in done:
            if not old._impl.removed:
                old.remove()

    # Uploads that never finish
    def _drop(self, transfer_uuid: str) -> None:
        upload = self._uploads.pop(transfer_uuid, None)
        self._server.gui._current_file_upload_states.pop(transfer_uuid, None)
        own = self._own_gui(upload.client_id) if upload is not None else None
        if own is not None:  # (an upload to a page's own button is assembled by its own GUI)
            own._current_file_upload_states.pop(transfer_uuid, None)

    def _drop_expired(self) -> None:
        now = time.monotonic()
        for tid in [t for t, u in self._uploads.items() if u.expires <= now]:
            client_id = self._uploads[tid].client_id
            log.warning("dropped an upload from client %d: not finished in time", client_id)
            self._drop(tid)

    def _expire(self, transfer_uuid: str) -> None:
        with self._lock:
            self._drop_expired()

    def __len__(self) -> int:
        """Uploads in flight."""
        return len(self._uploads)

    def forget(self, client_id: int) -> None:
        """A page left: its uploads go."""
        with self._lock:
            for tid in [t for t, u in self._uploads.items() if u.client_id == client_id]:
                self._drop(tid)
            for tid in [t for t, (c, _) in self._closed.items() if c == client_id]:
                del self._closed[tid]
            self._notices.pop(client_id, None)


def _size(count: int) -> str:
    """A file's size for reading: "4.7 MB", "10.0 kB", "500 bytes"."""
    if count >= 1_000_000:
        return f"{count / 1e6:.1f} MB"
    return f"{count / 1e3:.1f} kB" if count >= 1000 else f"{count} bytes"
