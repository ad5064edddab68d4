"""send_at_once: a server's pages get each batch of messages without viser's 1/60 s wait, whole and in
order (the wait's length itself is a matter for bench/, not for a timed test)."""

from __future__ import annotations

import viser
from waiting import wait_for
from wsclient import WsClient

from app.server.sending import send_at_once


def _texts(client: WsClient) -> list[str]:
    """The markdown contents the page was sent, in the order they came."""
    return [
        m["props"]["_markdown"]
        for m in client.messages()
        if m.get("type") == "GuiMarkdownMessage" and "props" in m
    ]


def test_a_page_gets_every_batch_whole_and_in_order_from_buffers_that_do_not_wait():
    """The broadcast buffer and the buffer of a page that connects afterwards both send at once, and
    the page still gets two atomic batches complete, the first before the second, and a message its
    own handle sends."""
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        assert send_at_once(server)
        client = WsClient(f"ws://127.0.0.1:{server.get_port()}")
        try:
            page = next(iter(wait_for(lambda: server.get_clients(), 10.0, "the page connected").values()))
            own = page._websock_connection._state.message_buffer
            buffers = (server._websock_server._broadcast_buffer, own)
            assert [b.window_duration_sec for b in buffers] == [0.0, 0.0]
            for batch in ("a", "b"):
                with server.atomic():
                    for i in range(3):
                        server.gui.add_markdown(f"{batch}{i}")
            page.gui.add_markdown("own")
            wanted = ["a0", "a1", "a2", "b0", "b1", "b2"]

            def all_came() -> list[str] | None:
                texts = _texts(client)
                return texts if {*wanted, "own"} <= set(texts) else None

            texts = wait_for(
                all_came,
                10.0,
                lambda: f"the seven texts (got {_texts(client)})",
            )
            assert [t for t in texts if t in wanted] == wanted
        finally:
            client.close()
    finally:
        server.stop()


def test_a_server_without_the_wait_is_left_as_it_is():
    """Another viser (no websocket server's buffers where 1.1 has them): False, nothing raised."""

    class Other:
        pass

    assert send_at_once(Other()) is False  # type: ignore[arg-type]
