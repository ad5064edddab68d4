"""A small websocket client that speaks viser's protocol, as a hostile (or honest) script would.

It runs its own asyncio loop in a thread, so that tests stay synchronous: `send` a message (a viser
message object, or any dict, or raw bytes), and `messages()` returns what the server sent so far,
decoded (zstd-framed msgpack, as viser sends it).
"""

from __future__ import annotations

import asyncio
import contextlib
import socket
import threading
import time
from typing import Any
from urllib.parse import urlsplit

import msgspec
import viser
import websockets
import zstandard
from viser import _messages


def camera_message() -> _messages.ViewerCameraMessage:
    """The first message a browser sends: viser counts a client as connected from then on."""
    return _messages.ViewerCameraMessage(
        (1.0, 0.0, 0.0, 0.0), (3.0, -2.0, 1.7), 1.0, 0.01, 100.0, 720, 1280, (0.3, -0.6, 0.7), (0, 0, 1)
    )


def encode(message: Any) -> bytes:
    """Bytes on the wire for a viser message or a plain dict (which may be anything at all)."""
    if isinstance(message, bytes):
        return message
    if isinstance(message, _messages.Message):
        message = message.as_serializable_dict()
    return msgspec.msgpack.encode(message)


def _decode_frames(raw: bytes, dctx: zstandard.ZstdDecompressor) -> list[dict]:
    """viser's frame: 8 bytes of msgpack size, 8 of compressed size, then zstd msgpack {messages: ...}."""
    size = int.from_bytes(raw[8:16], "little")
    body = dctx.decompress(raw[16 : 16 + size], max_output_size=1 << 28)
    return list(msgspec.msgpack.decode(body)["messages"])


class WsClient:
    """One websocket connection to a viser server; `read=False` never reads (a stalled client)."""

    def __init__(
        self,
        url: str,
        *,
        origin: str | None = None,
        host: str | None = None,
        read: bool = True,
        first: tuple = (),
    ) -> None:
        """`first`: messages sent the moment the socket opens, before the camera (a race with the
        server's handshake checks)."""
        self.url, self.origin, self.host, self.read, self.first = url, origin, host, read, first
        self.received: list[bytes] = []
        self.closed: tuple[int, str] | None = None
        self._loop = asyncio.new_event_loop()
        self._ws: Any = None
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        if not self._ready.wait(10.0):
            raise TimeoutError("websocket did not open")
        if self._error is not None:
            raise self._error

    def _run(self) -> None:
        asyncio.set_event_loop(self._loop)
        self._loop.run_until_complete(self._main())

    async def _main(self) -> None:
        headers = {}
        if self.origin is not None:
            headers["Origin"] = self.origin
        url, extra = self.url, {}
        parts = urlsplit(self.url)
        if self.host is not None:  # connect to the server's address, but name another host (rebinding)
            extra["sock"] = socket.create_connection((parts.hostname, parts.port))
            url = f"ws://{self.host}/"
        elif not self.read:
            # A small receive buffer, set before connecting: Linux grows a socket's buffer up to
            # net.ipv4.tcp_rmem's maximum (32 MiB here), which took several downloads in at times,
            # so that the client was not stalled when the test needed it to be.
            sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 16)
            sock.connect((parts.hostname, parts.port))
            extra["sock"] = sock
        try:
            self._ws = await websockets.connect(
                url,
                **extra,
                subprotocols=[f"viser-v{viser.__version__}"],
                max_size=None,
                compression=None,
                additional_headers=headers,
                max_queue=None if self.read else 1,
            )
        except BaseException as exc:  # report to the constructor
            self._error = exc
            self._ready.set()
            return
        try:
            try:
                for message in self.first:
                    await self._ws.send(encode(message))
                await self._ws.send(encode(camera_message()))
            finally:
                self._ready.set()
            if not self.read:  # stop reading the socket: what the server sends piles up on its side
                self._ws.transport.pause_reading()
                await self._ws.wait_closed()
                return
            async for raw in self._ws:
                self.received.append(raw)
        except websockets.ConnectionClosed:
            pass
        finally:
            self.closed = (self._ws.close_code, self._ws.close_reason)

    def send(self, message: Any) -> None:
        """Send one message (a viser message, a dict, or raw bytes)."""
        asyncio.run_coroutine_threadsafe(self._ws.send(encode(message)), self._loop).result(10.0)

    def messages(self) -> list[dict]:
        """Every message received so far, decoded."""
        dctx = zstandard.ZstdDecompressor()
        out: list[dict] = []
        for raw in list(self.received):
            if isinstance(raw, bytes) and len(raw) > 16:
                out.extend(_decode_frames(raw, dctx))
        return out

    def wait_closed(self, timeout: float = 10.0) -> tuple[int, str] | None:
        """Wait until the server closes the connection; returns (code, reason) or None."""
        end = time.monotonic() + timeout
        while self.closed is None and time.monotonic() < end:
            time.sleep(0.05)
        return self.closed

    def close(self) -> None:
        """Close the connection and end the thread."""
        if self._ws is not None and self.closed is None:
            # A closing handshake can wait behind what the server still has queued: after a short
            # try, drop the socket (the server sees a closed connection either way).
            if self.read:
                with contextlib.suppress(Exception):
                    asyncio.run_coroutine_threadsafe(self._ws.close(), self._loop).result(0.5)
            if self.closed is None:
                self._loop.call_soon_threadsafe(self._ws.transport.abort)
        self._thread.join(5.0)
