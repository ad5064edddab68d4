"""--sandbox with protocol-level clients: each page gets a private run up to the limit, a page beyond
it is told so, and a page that leaves takes its run's threads with it."""

from __future__ import annotations

import threading
from collections.abc import Iterator

import pytest
from waiting import wait_for
from wsclient import WsClient

from app.dashboard import Dashboard


@pytest.fixture(scope="module")
def sandbox() -> Iterator[Dashboard]:
    d = Dashboard(port=0, verbose=False, classroom=True, local_drives=False, sandbox=1)
    assert d.sandbox is not None
    yield d
    d.close()


def _texts(client: WsClient) -> str:
    """The markdown the page was sent."""
    return " ".join(str(m.get("props", {}).get("_markdown", "")) for m in client.messages())


def test_private_runs_up_to_the_limit_and_their_threads_end_with_their_page(sandbox):
    url = f"ws://127.0.0.1:{sandbox.server.get_port()}"
    first = WsClient(url)
    try:
        (page,) = wait_for(lambda: sorted(sandbox.sandbox.views) or None, 30.0, "the first page's view")
        view = sandbox.sandbox.views[page]
        assert view.live is not sandbox.live and view.live.alive
        wait_for(
            lambda: view.live.snapshot() is not None and view.live.snapshot().status == "running",
            30.0,
            "runs",
        )
        second = WsClient(url)
        try:
            wait_for(lambda: "No private run is free" in _texts(second), 30.0, "the second page told")
            assert sorted(sandbox.sandbox.views) == [page] and sandbox.sandbox.private == {page}
        finally:
            second.close()
    finally:
        first.close()
    wait_for(lambda: not sandbox.sandbox.views, 30.0, "the view closed with its page")
    wait_for(lambda: not view.live.alive, 10.0, "its run's thread ended")
    assert sandbox.live.alive  # the presenter's run goes on
    names = [t.name for t in threading.enumerate()]
    assert names.count("smc-render") == 0, names  # (no shared view in sandbox mode; the page's is gone)
