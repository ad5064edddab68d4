"""--sandbox with protocol-level clients: each page gets a private run up to the limit, a page beyond
it is told so and watches the presenter's run, and a page that leaves takes its run's threads with
it."""

from __future__ import annotations

import threading
from collections.abc import Iterator

import pytest
from processes import children
from waiting import wait_for
from wsclient import WsClient

from app.dashboard import Dashboard


@pytest.fixture(scope="module")
def sandbox() -> Iterator[Dashboard]:
    d = Dashboard(port=0, verbose=False, classroom=True, local_drives=False, sandbox=1, sandbox_workers=1)
    assert d.sandbox is not None
    # (Its worker loads numba first: seconds, more on a loaded machine, before the presenter's run
    # publishes. A test that is the first of this module to run must not find no snapshot.)
    wait_for(lambda: d.live.snapshot() is not None, 120.0, "the presenter's run's first snapshot")
    yield d
    d.close()


def _texts(client: WsClient) -> str:
    """The markdown the page was sent."""
    return " ".join(str(m.get("props", {}).get("_markdown", "")) for m in client.messages())


def test_private_runs_up_to_the_limit_and_their_threads_end_with_their_page(sandbox):
    """Up to the limit each page has a private run; a page beyond it is told so and watches the
    presenter's run through a view whose controls are greyed and refused; each run's threads end
    with its page."""
    from viser import _messages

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
        before = set(sandbox.server.get_clients())
        second = WsClient(url)
        try:
            wait_for(lambda: "No private run is free" in _texts(second), 30.0, "the second page told")
            other = _joined(sandbox, before)
            # It watches the presenter's run (not a blank page): a view of it, its own controls refused.
            watcher = wait_for(lambda: sandbox.sandbox.views.get(other), 30.0, "the second page's view")
            assert watcher.live is sandbox.live and sandbox.sandbox.private == {page}
            rho = watcher.controls.sliders["rho"]
            assert rho.disabled  # greyed on that page
            # The Run buttons too (a button group's handle cannot be greyed: the page is told so),
            # and not the downloads, which a watcher may take home.
            run = watcher.controls.run.buttons._impl.uuid

            def greyed(m: dict) -> bool:
                update = m.get("type") == "GuiUpdateMessage" and m.get("uuid") == run
                return update and bool(m["updates"].get("disabled"))

            wait_for(lambda: any(greyed(m) for m in second.messages()), 10.0, "the Run buttons greyed")
            assert not any(b.disabled for b in watcher.downloads.buttons)
            refused, before_rho = sandbox.guard.refused, sandbox.live.snapshot().settings.config.smc.rho
            second.send(_messages.GuiUpdateMessage(rho._impl.uuid, {"value": 7.0}))
            wait_for(lambda: sandbox.guard.refused > refused, 10.0, "its own slider refused")
            assert sandbox.live.snapshot().settings.config.smc.rho == before_rho
        finally:
            second.close()
    finally:
        first.close()
    wait_for(lambda: not sandbox.sandbox.views, 30.0, "the view closed with its page")
    wait_for(lambda: not view.live.alive, 10.0, "its run's thread ended")
    assert sandbox.live.alive  # the presenter's run goes on
    names = [t.name for t in threading.enumerate()]
    assert names.count("smc-render") == 0, names  # (no shared view in sandbox mode; the page's is gone)


def _joined(dash: Dashboard, before: set[int]) -> int:
    (client_id,) = wait_for(lambda: set(dash.server.get_clients()) - before or None, 10.0, "joined")
    return client_id


def _enter_key(dash: Dashboard, client: WsClient, page: int) -> Dashboard:
    """Type the presenter key into the page's key box; its view once it is of the presenter's run."""
    from viser import _messages

    box = wait_for(lambda: dash.classroom.key_boxes.get(page), 10.0, "its key box")
    client.send(_messages.GuiUpdateMessage(box._impl.uuid, {"value": dash.classroom.key}))
    return wait_for(
        lambda: (v := dash.sandbox.views.get(page)) is not None and v.live is dash.live and v,
        30.0,
        "the presenter's run",
    )


def test_a_students_own_controls_are_checked_like_shared_ones(sandbox):
    """A private view's inputs live in the page's own GUI: a value beyond a slider's range is
    clamped there too, and an upload larger than its button takes is refused."""
    from viser import _messages

    c = WsClient(f"ws://127.0.0.1:{sandbox.server.get_port()}")
    try:
        page = _joined(sandbox, set())
        view = wait_for(lambda: sandbox.sandbox.views.get(page), 30.0, "its view")
        beta = view.controls.sliders["beta"]
        c.send(_messages.GuiUpdateMessage(beta._impl.uuid, {"value": 1e12}))
        wait_for(lambda: view.controls.applied.config.smc.beta == beta._impl.props.max, 10.0, "clamped")
        refused = sandbox.guard.refused
        upload = _messages.FileTransferStartUpload(
            view.settings_files.load._impl.uuid, "t1", "huge.json", "application/json", 1 << 20, 1 << 40
        )
        c.send(upload)
        wait_for(lambda: sandbox.guard.refused > refused, 10.0, "the oversized upload refused")
        assert sandbox.guard.uploads_in_flight == 0
    finally:
        c.close()
    wait_for(lambda: not sandbox.sandbox.views, 30.0, "closed")


def test_a_key_entered_while_the_view_builds_leaves_one_view(sandbox):
    """The key box comes before the private view is built: a key sent at once waits for the build,
    then trades the private run for the presenter's; no second view or thread is left."""

    c = WsClient(f"ws://127.0.0.1:{sandbox.server.get_port()}")
    try:
        page = _joined(sandbox, set())
        view = _enter_key(sandbox, c, page)
        assert sandbox.sandbox.private == set()
        renders = [t for t in threading.enumerate() if t.name == "smc-render"]
        wait_for(lambda: len([t for t in threading.enumerate() if t.name == "smc-render"]) == 1, 10.0, "one")
        assert view._render_thread in renders
    finally:
        c.close()
    wait_for(lambda: not sandbox.sandbox.views, 30.0, "closed")
    wait_for(lambda: not [t for t in threading.enumerate() if t.name == "smc-render"], 10.0, "no render left")


def test_two_presenter_pages_follow_each_other(sandbox):
    """Two pages that drive the presenter's run: what one applies, the other's controls show (so
    that its next change does not send its stale settings back)."""
    from viser import _messages

    url = f"ws://127.0.0.1:{sandbox.server.get_port()}"
    pages, clients = [], []
    try:
        for _ in range(2):
            before = set(sandbox.server.get_clients())
            clients.append(WsClient(url))
            page = _joined(sandbox, before)
            _enter_key(sandbox, clients[-1], page)
            pages.append(page)
        a, b = (sandbox.sandbox.views[p] for p in pages)
        rho = a.controls.sliders["rho"]
        clients[0].send(_messages.GuiUpdateMessage(rho._impl.uuid, {"value": 2.5}))
        wait_for(lambda: sandbox.live.snapshot().settings.config.smc.rho == 2.5, 10.0, "applied")
        wait_for(lambda: b.controls.applied.config.smc.rho == 2.5, 10.0, "the other page follows")
        assert b.controls.sliders["rho"].value == 2.5
    finally:
        for c in clients:
            c.close()
    wait_for(lambda: not sandbox.sandbox.views, 30.0, "closed")


def test_a_recording_opened_at_start_becomes_the_presenters_run(sandbox, tmp_path):
    """`--sandbox --open DIR`: no shared panel to load it through, so the recording goes straight
    into the presenter's run (a UR5 one here: the arm changes with it), paused at its end; a
    presenter page then gets a view of that arm and those settings."""

    from smc_core.cli import main
    from smc_core.recording import read_recording

    out = tmp_path / "ur5"
    assert main(["run", "--robot", "ur5", "--duration", "0.5", "--out", str(out)]) == 0
    sandbox.open_shared(read_recording(out))
    snap = wait_for(
        lambda: (s := sandbox.live.snapshot()) and s.message.startswith("recording") and s, 30.0, "opened"
    )
    assert len(snap.settings.config.initial_offset) == 6 and snap.status == "paused"
    c = WsClient(f"ws://127.0.0.1:{sandbox.server.get_port()}")
    try:
        page = _joined(sandbox, set())
        view = _enter_key(sandbox, c, page)
        assert view.current_model.n == 6 and view.controls.applied == snap.settings
    finally:
        c.close()
    wait_for(lambda: not sandbox.sandbox.views, 30.0, "closed")


def test_a_students_landscape_ends_with_the_page_mid_chunk_and_none_starts_after(sandbox):
    """A page that leaves during its landscape's longest chunk (six 20 s runs at dt = 0.1 ms, about
    half a minute of work) takes the worker process with it: once the view is closed, the worker
    is gone. A Run that arrives as a view closes starts nothing."""
    c = WsClient(f"ws://127.0.0.1:{sandbox.server.get_port()}")
    try:
        page = _joined(sandbox, set())
        view = wait_for(lambda: sandbox.sandbox.views.get(page), 30.0, "its view")
        ls = view.landscape
        view.controls.dt.value = "0.1 ms"
        ls.x_n.value = ls.y_n.value = 12
        ls.duration.value = 20.0
        before = children()
        assert ls.start()
        wait_for(lambda: children() - before, 30.0, "its worker process")
    finally:
        c.close()
    wait_for(lambda: not view.live.alive, 30.0, "the view closed with its page")
    assert not children() - before, "the landscape's worker outlived its page"
    assert not ls.start() and not children() - before  # (a click delivered after the close)


def test_every_run_of_a_sandbox_simulates_in_a_worker_process(sandbox):
    """The presenter's run and a student's private run are RemoteRuns over the host's worker
    processes: the server has no simulation thread of its own, and a private run still plays."""
    from smc_core.live import RemoteRun

    assert isinstance(sandbox.live, RemoteRun) and sandbox.workers is not None
    c = WsClient(f"ws://127.0.0.1:{sandbox.server.get_port()}")
    try:
        (page,) = wait_for(lambda: sorted(sandbox.sandbox.views) or None, 30.0, "the page's view")
        run = sandbox.sandbox.views[page].live
        assert isinstance(run, RemoteRun) and run is not sandbox.live
        wait_for(lambda: (s := run.snapshot()) is not None and s.status == "running" and s.t > 0.2, 60.0)
        assert "smc-live" not in [t.name for t in threading.enumerate()]
    finally:
        c.close()
    wait_for(lambda: not sandbox.sandbox.views, 30.0, "closed")


def test_the_default_number_of_private_runs_grows_with_the_workers():
    """--sandbox alone allows 10 private runs per worker process, at most 24, and 8 in the server."""
    from app.__main__ import default_sandboxes, parser

    assert [default_sandboxes(w) for w in (0, 1, 2, 3, 8)] == [8, 10, 20, 24, 24]
    assert parser().parse_args(["--sandbox", "5", "--sandbox-workers", "0"]).sandbox_workers == 0
    with pytest.raises(SystemExit):
        parser().parse_args(["--sandbox-workers", "-1"])


def test_pages_that_come_and_go_leave_the_servers_threads_as_they_were(sandbox):
    """A class arriving and leaving at once (rounds of eight pages, each gone after its view is built
    or before) leaves the server as many threads as before, give or take three: views are built on
    threads that end with the build, not on viser's callback pool, which keeps every thread it
    started."""
    url = f"ws://127.0.0.1:{sandbox.server.get_port()}"
    one = WsClient(url)  # (a server's first page starts viser's pool: two threads, once)
    wait_for(lambda: sandbox.sandbox.views, 30.0, "the first page's view")
    one.close()
    wait_for(lambda: not sandbox.sandbox.views, 30.0, "no page left from before")
    baseline = threading.active_count()
    for n in range(3):
        clients = [WsClient(url) for _ in range(8)]
        if n:  # (the first round leaves while its views are built; the others once they are)
            wait_for(lambda: len(sandbox.sandbox.views) == 8, 60.0, "eight views")
        for c in clients:
            c.close()
        wait_for(lambda: not sandbox.sandbox.views and not sandbox.server.get_clients(), 60.0, "gone")
    wait_for(
        lambda: threading.active_count() <= baseline + 3,
        10.0,
        lambda: f"{threading.active_count()} threads, {baseline} before: {_names()}",
    )


def _names() -> list[str]:
    return sorted(t.name for t in threading.enumerate())
