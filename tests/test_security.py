"""The dashboard against a hostile client: each attack a tester found, then an honest client's checks.

A protocol-level client (tests/wsclient.py) on 127.0.0.1 sends what no control of the page can
produce; after each attack a second, honest client must still pause, play, reset and move every
control, and what the attack tried to leave in the server's memory must be gone.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator

import pytest
from processes import children
from viser import _messages
from waiting import wait_for
from wsclient import WsClient

from app.dashboard import Dashboard, queued_download_bytes
from app.search.landscape import DURATION, MAX_POINTS
from smc_core import PARAMETERS
from smc_core.live import Pause, Play, Reset


@pytest.fixture(scope="module")
def url(dash) -> str:
    return f"ws://127.0.0.1:{dash.server.get_port()}"


@pytest.fixture
def attacker(url, dash) -> Iterator[WsClient]:
    c = WsClient(url)
    wait_for(lambda: c.closed is not None or len(dash.server.get_clients()) > 0, what="attacker connected")
    yield c
    c.close()


def update(handle, value) -> _messages.GuiUpdateMessage:
    return _messages.GuiUpdateMessage(handle._impl.uuid, {"value": value})


def applied(dash: Dashboard):
    """The settings the simulation thread runs with now."""
    return dash.live.snapshot().settings


def through_the_guard(dash: Dashboard, client: WsClient) -> None:
    """Wait until what `client` sent so far has been through the guard: it sends an honest change
    of λ₂ (no compare-mode law uses it) and the run takes it. A client's messages are checked in
    the order sent, so whatever the guard refused before it has been refused by then."""
    lambda2 = dash.view.controls.sliders["lambda2"]
    target = 101.0 if applied(dash).config.smc.lambda2 != 101.0 else 102.0
    client.send(update(lambda2, target))
    wait_for(
        lambda: applied(dash).config.smc.lambda2 == target,
        what=lambda: (
            f"the honest change after them (λ₂ {applied(dash).config.smc.lambda2} in force, "
            f"{target} sent; the client closed: {client.closed})"
        ),
    )


def _first(value):
    return value[0] if isinstance(value, tuple) else value


def honest_client_drives_everything(dash: Dashboard, url: str) -> None:
    """A second client pauses, plays, resets and moves every slider, and the run follows each."""
    c = WsClient(url)
    try:
        buttons = dash.view.controls.run_buttons
        c.send(update(buttons, "Play"))
        wait_for(lambda: dash.live.snapshot().playing, what="Play")
        c.send(update(buttons, "Pause"))
        wait_for(lambda: not dash.live.snapshot().playing, what="Pause")
        c.send(update(buttons, "Reset"))
        wait_for(lambda: dash.live.snapshot().t == 0.0, what="Reset")
        for key, handle in dash.view.controls.sliders.items():
            props = handle._impl.props
            target = props.min + 0.5 * (props.max - props.min) if handle.value != props.min else props.max
            c.send(update(handle, target))
            wait_for(
                lambda p=PARAMETERS[key], t=target: math.isclose(
                    p.get(applied(dash).config), t, rel_tol=1e-9
                ),
                what=f"{key} = {target}",
            )
        for key, handles in dash.view.controls.per_joint.items():
            props = handles[0]._impl.props
            value = float(props.max if handles[0].value != props.max else props.min)
            c.send(update(handles[0], value))
            wait_for(
                lambda p=PARAMETERS[key], v=value: _first(p.get(applied(dash).config)) == v,
                what=f"{key} joint 1 = {value}",
            )
        ctl = dash.view.controls
        for handle, choice, check in (
            (ctl.mode, "SMC (eq. 12)", lambda s: s.mode == "smc"),
            (ctl.speed, "2×", lambda s: s.speed == 2.0),
            (ctl.loop, False, lambda s: s.loop is False),
            (ctl.friction, False, lambda s: s.config.plant.friction is False),
            (ctl.dt, "2 ms", lambda s: s.config.dt == 2e-3),
        ):
            c.send(update(handle, choice))
            wait_for(lambda f=check: f(applied(dash)), what=f"{handle.label} = {choice}")
        # Reset to defaults puts every control back, speed and loop included.
        c.send(update(ctl.defaults, True))
        wait_for(
            lambda: applied(dash) == ctl._applied and applied(dash).config.smc == ctl._base.smc,
            what="defaults",
        )
        s = applied(dash)
        assert (s.mode, s.speed, s.loop, s.config.dt, s.config.plant.friction) == (
            "compare",
            1.0,
            True,
            1e-3,
            True,
        )
    finally:
        c.close()


def test_property_injection_changes_nothing(dash, url, attacker):
    """A message that sets update_cb, removed or sync_cb is refused, and every control still works."""
    run = dash.view.controls.run_buttons
    beta = dash.view.controls.sliders["beta"]
    before = dash.guard.refused
    attacker.send(_messages.GuiUpdateMessage(run._impl.uuid, {"update_cb": []}))
    attacker.send(_messages.GuiUpdateMessage(beta._impl.uuid, {"removed": True}))
    attacker.send(_messages.GuiUpdateMessage(beta._impl.uuid, {"sync_cb": None}))
    attacker.send(_messages.GuiUpdateMessage(beta._impl.uuid, {"value": 3.0, "disabled": True}))
    wait_for(lambda: dash.guard.refused == before + 4, what="four refusals")
    assert run._impl.update_cb and beta._impl.sync_cb is not None
    assert not beta._impl.removed and not beta.disabled
    honest_client_drives_everything(dash, url)


def test_an_upload_into_a_control_is_refused(dash, url, attacker):
    """A zero-byte upload aimed at a slider leaves it a number that every browser can still move."""
    for handle in (dash.view.controls.sliders["beta"], dash.view.controls.per_joint["beta"][1]):
        attacker.send(
            _messages.FileTransferStartUpload(handle._impl.uuid, "t-" + handle._impl.uuid, "x", "a/b", 0, 0)
        )
    wait_for(lambda: not dash.server.gui._current_file_upload_states, what="no upload state")
    through_the_guard(dash, attacker)
    assert isinstance(dash.view.controls.sliders["beta"].value, float)
    assert isinstance(dash.view.controls.per_joint["beta"][1].value, float)
    honest_client_drives_everything(dash, url)


def test_values_no_widget_can_produce_are_refused_or_clamped(dash, url, attacker):
    """NaN and inf are refused and snap back; out-of-range numbers are clamped; unknown options refused."""
    c = dash.view.controls
    beta = c.sliders["beta"]
    attacker.send(update(c.defaults, True))
    wait_for(lambda: applied(dash).config.smc == c._base.smc, what="defaults")
    start = float(beta.value)
    for bad in (math.nan, math.inf, -math.inf, "12", [1.0], True):
        attacker.send(update(beta, bad))
    through_the_guard(dash, attacker)
    assert beta.value == start and applied(dash).config.smc.beta == start
    # The sender's widget is told the value in force (it had shown its own).
    wait_for(
        lambda: any(
            m.get("type") == "GuiUpdateMessage" and m.get("uuid") == beta._impl.uuid
            and m["updates"].get("value") == start
            for m in attacker.messages()
        ),
        what="snap-back message",
    )  # fmt: skip
    for huge, expected in ((1e308, beta._impl.props.max), (2**63, beta._impl.props.max), (-1.0, 0.5)):
        attacker.send(update(beta, huge))
        wait_for(lambda e=expected: applied(dash).config.smc.beta == e, what=f"beta clamped to {expected}")
    for handle in (c.mode, c.speed, c.dt, c.task, dash.view.robot, dash.view.landscape.metric):
        attacker.send(update(handle, "bogus"))
    attacker.send(update(c.loop, "false"))
    attacker.send(update(c.run_buttons, "Explode"))
    through_the_guard(dash, attacker)
    assert (
        c.mode.value == "Compare SMC and USOSMO-SMC"
        and c.loop.value is True
        and dash.view.robot.value == "arm3"
    )
    assert dash.view.landscape.metric.value in dash.view.landscape.metric.options
    honest_client_drives_everything(dash, url)


def test_landscape_sizes_are_bounded_on_the_server(dash, attacker):
    """A 400-point axis and a 3000 s run length arrive as the widgets' own limits."""
    ls = dash.view.landscape
    attacker.send(update(ls.x_n, 400))
    attacker.send(update(ls.y_n, 400))
    attacker.send(update(ls.duration, 3000.0))
    wait_for(lambda: ls.x_n.value == MAX_POINTS and ls.y_n.value == MAX_POINTS, what="points clamped")
    wait_for(lambda: ls.duration.value == DURATION[1], what="duration clamped")
    assert isinstance(ls.x_n.value, int)


def test_a_stalled_client_cannot_pile_up_downloads(dash, url):
    """Ten clicks of Download CSV from a client that never reads send one set of files, not ten."""
    dash.view.controls.speed.value = "as fast as possible"
    # Paused by the run itself at 16 s: a Pause sent once t > 15 s came after the 20 s run had
    # looped back to its start at times, and a short log's files fit in the sockets' buffers, which
    # let every download arrive.
    dash.live.submit(Play(until=16.0))
    wait_for(lambda: (s := dash.live.snapshot()).status == "paused" and abs(s.t - 16.0) < 1e-6, 60.0, "16 s")
    one_set = sum(len(t.encode()) for t in dash.live.export_csv().values())
    clients = dash.server.get_clients
    earlier = set(clients())
    stalled = WsClient(url, read=False)
    try:
        # Its own handle, not the newest one: an earlier test's client may still be leaving.
        new = wait_for(lambda: set(clients()) - earlier, what="the stalled client")
        (client,) = (clients()[i] for i in new)
        before = dict(dash.view.downloads.counts)
        for _ in range(10):
            stalled.send(update(dash.view.downloads.download, True))
            time.sleep(0.2)
        wait_for(
            lambda: dash.view.downloads.counts["refused"] == before.get("refused", 0) + 9,
            what=lambda: (
                f"nine refused (before: {before}; now: {dash.view.downloads.counts}; "
                f"still connected: {client.client_id in clients()})"
            ),
        )
        assert dash.view.downloads.counts["sent"] == before.get("sent", 0) + 1
        assert queued_download_bytes(client) <= one_set
    finally:
        stalled.close()
        dash.view.controls.speed.value = "1×"
        dash.live.submit(Reset())


def test_cross_site_origins_and_foreign_hosts_are_refused(dash, url):
    """A page from another origin (or none, or a rebound DNS name) gets no session; its own page does."""
    port = dash.server.get_port()
    for origin, host in (
        ("http://evil.example", None),
        ("null", None),
        (f"http://localhost:{port}", None),  # the page's host is 127.0.0.1:port, not localhost
        (f"http://evil.example:{port}", f"evil.example:{port}"),  # DNS rebinding
    ):
        c = WsClient(url, origin=origin, host=host)
        closed = c.wait_closed()
        c.close()
        assert closed is not None and closed[0] == 1008, (origin, host, closed)
    ok = WsClient(url, origin=f"http://127.0.0.1:{port}")
    try:
        wait_for(lambda: len(ok.received) > 0, what="the page's own origin is served")
        assert ok.closed is None
    finally:
        ok.close()


def test_a_malformed_frame_closes_only_that_connection(dash, url, caplog):
    """Garbage bytes, a text frame or a message of the wrong shape: one log line, the server goes on."""
    for junk in (b"\x00garbage", {"type": "GuiUpdateMessage", "uuid": 5, "updates": [1, 2]}):
        c = WsClient(url)
        c.send(junk)
        c.wait_closed(2.0)
        c.close()
    assert not [r for r in caplog.records if r.exc_info], "a traceback reached the log"
    honest_client_drives_everything(dash, url)


def test_a_value_the_core_refuses_snaps_back_to_the_value_in_force(dash):
    """β = 0 (which no slider allows but code can set) is refused by the core; the slider shows β again."""
    beta = dash.view.controls.sliders["beta"]
    in_force = applied(dash).config.smc.beta
    beta.value = 0.0  # runs the callback in this thread, as a browser's change would in the pool
    assert beta.value == in_force and applied(dash).config.smc.beta == in_force


def test_a_landscape_can_be_cancelled_and_its_worker_ends(dash, url):
    """The largest landscape the page allows starts, Cancel stops it, and no worker process is left."""
    ls = dash.view.landscape
    c = WsClient(url)
    try:
        c.send(update(ls.x_n, MAX_POINTS))
        c.send(update(ls.y_n, MAX_POINTS))
        c.send(update(ls.duration, DURATION[1]))
        wait_for(lambda: ls.duration.value == DURATION[1] and ls.y_n.value == MAX_POINTS, what="sizes")
        c.send(update(ls.run, True))
        wait_for(lambda: not ls.cancel.disabled, what="the landscape to start")
        wait_for(lambda: children(), 30.0, "its worker process")
        c.send(update(ls.cancel, True))
        ls.wait(120.0)
        assert "cancelled" in ls.status.content
        wait_for(lambda: not children(), 10.0, "the worker to end")
    finally:
        c.close()


def test_a_refused_origin_gets_not_even_its_first_message_through(dash, url):
    """Frames sent the moment a cross-site socket opens (before the close) change nothing."""
    kd = dash.view.controls.sliders["disturbance_scale"]
    before = applied(dash).config.plant.disturbance_scale
    for _ in range(10):
        c = WsClient(url, origin="http://evil.example", first=(update(kd, 4.5), _messages.ShareUrlRequest()))
        c.wait_closed()
        c.close()
    honest = WsClient(url)
    try:
        through_the_guard(dash, honest)  # (and the refused ones' frames, which came before)
    finally:
        honest.close()
    assert kd.value == before and applied(dash).config.plant.disturbance_scale == before


def test_sharing_odd_cameras_and_huge_frames_are_refused(dash, url, attacker, monkeypatch):
    """No client opens viser's public share tunnel; a NaN camera is dropped and framing the cameras
    still works; a frame over the 4 MiB cap closes that connection only."""
    shared = []
    monkeypatch.setattr(dash.server, "request_share_url", lambda *a, **k: shared.append(1))
    attacker.send(_messages.ShareUrlRequest())
    nan = float("nan")
    odd = _messages.ViewerCameraMessage(
        (1.0, 0.0, 0.0, 0.0), (3.0, -2.0, 1.7), 1.0, 0.01, 100.0, 720, 1280, (0.3, -0.6, 0.7), (nan, nan, nan)
    )
    attacker.send(odd)
    through_the_guard(dash, attacker)
    assert not shared
    client = dash.server.get_clients()[max(dash.server.get_clients())]
    assert all(map(math.isfinite, client.camera.up_direction))
    dash.view.framing.robot_changed(dash.view.current_model)  # the robot switch's framing: no exception
    big = WsClient(url)
    big.send(_messages.GuiUpdateMessage("x", {"value": "y" * (5 * 1024 * 1024)}))
    closed = big.wait_closed()
    big.close()
    assert closed is not None and closed[0] == 1009
    honest_client_drives_everything(dash, url)


def test_many_stalled_downloads_do_not_block_the_controls(dash, url):
    """Ten non-reading browsers click Download CSV: at most MAX_DOWNLOADS are sent, and an honest
    slider change still applies at once (the downloads wait off viser's callback pool)."""
    from app.dashboard import MAX_DOWNLOADS

    dash.view.controls.speed.value = "as fast as possible"
    dash.live.submit(Play())
    wait_for(lambda: dash.live.snapshot().t > 15.0, 60.0, "15 s of log")
    dash.live.submit(Pause())
    before = dict(dash.view.downloads.counts)
    stalled = [WsClient(url, read=False) for _ in range(10)]
    try:
        wait_for(lambda: len(dash.server.get_clients()) >= 10, what="ten stalled pages connected")
        for c in stalled:
            c.send(update(dash.view.downloads.download, True))
        wait_for(
            lambda: sum(dash.view.downloads.counts.values()) == sum(before.values()) + 10, what="ten clicks"
        )
        assert dash.view.downloads.counts["sent"] - before.get("sent", 0) <= MAX_DOWNLOADS
        honest = WsClient(url)
        beta = dash.view.controls.sliders["beta"]
        target = 7.5 if beta.value != 7.5 else 8.0
        start = time.monotonic()
        honest.send(update(beta, target))
        wait_for(lambda: applied(dash).config.smc.beta == target, 5.0, "the honest change")
        assert time.monotonic() - start < 2.0
        honest.close()
    finally:
        for c in stalled:
            c.close()
        dash.view.controls.speed.value = "1×"
        dash.live.submit(Reset())


def test_two_browsers_moving_gains_at_once_leave_the_run_on_what_the_panel_shows(dash, url):
    """Concurrent moves of β and of β's per-joint sliders: afterwards the run uses what the sliders show."""
    a, b = WsClient(url), WsClient(url)
    try:
        beta = dash.view.controls.sliders["beta"]
        joint = dash.view.controls.per_joint["beta"][0]
        for i in range(20):
            a.send(update(beta, 5.0 + (i % 7)))
            b.send(update(joint, 20.0 + (i % 5)))
        through_the_guard(dash, a)
        through_the_guard(dash, b)
        wait_for(lambda: applied(dash) == dash.view.controls.settings(), what="run == panel")
    finally:
        a.close()
        b.close()
        dash.view.controls.load(
            __import__("app.controls.panel", fromlist=["PRESETS"]).PRESETS["Letter, Table 1"]()
        )


def test_with_y_none_the_y_inputs_are_disabled_and_refuse_changes(dash, attacker):
    """Landscape y = none: the y range and points are disabled, so a client cannot set them."""
    ls = dash.view.landscape
    ls.y.value = "none"
    try:
        assert ls.y_lo.disabled and ls.y_hi.disabled and ls.y_n.disabled
        before = ls.y_n.value
        attacker.send(update(ls.y_n, 3))
        through_the_guard(dash, attacker)
        assert ls.y_n.value == before
    finally:
        ls.y.value = "pi1"
    assert not ls.y_n.disabled
