"""How the server's messages leave: each render pass's at once, without viser's wait.

viser sends a page its messages in windows: after a window, and before one that follows a quiet
spell, it waits 1/60 s for more to join it. Every render pass here pushes its messages together
(`server.atomic()`), so the wait gathers nothing; it only delays each pass's frame by 17 ms and
wakes the event loop twice more per pass, three wakes a pass in all for each of a page's two
message buffers (its own and the broadcast one). On this virtual machine a core is slow for a while
after each sleep (`bench/bench_wake.py`), so those wakes cost more than the work they do.
`send_at_once(server)` sets the wait to nothing on the broadcast buffer and on each page's own
buffer as the page connects: the loop wakes once per pass (the voluntary context switches of its
thread went from 67 to 21 a second with one page; docs/performance.md says what it saved).

Written for viser 1.1 (`AsyncMessageBuffer.window_duration_sec`); on a viser without it the function
changes nothing and says so in the log.
"""

from __future__ import annotations

import logging
from typing import Any

import viser

log = logging.getLogger(__name__)


def send_at_once(server: viser.ViserServer) -> bool:
    """Make `server` send each window of messages as soon as it has one. True if it could (viser
    1.1's buffers), False if this viser has no such wait (then nothing changed)."""
    ws: Any = getattr(server, "_websock_server", None)
    broadcast: Any = getattr(ws, "_broadcast_buffer", None)
    if ws is None or not hasattr(broadcast, "window_duration_sec"):
        log.info("viser %s has no message window to shorten; its pages wait for it", viser.__version__)
        return False
    broadcast.window_duration_sec = 0.0

    def on_connect(conn: Any) -> None:  # (runs before the page's message producers start)
        buffer: Any = getattr(getattr(conn, "_state", None), "message_buffer", None)
        if hasattr(buffer, "window_duration_sec"):
            buffer.window_duration_sec = 0.0

    ws.on_client_connect(on_connect)
    return True
