"""The message guard on its own: what each kind of control accepts, the handshake rule, uploads."""

from __future__ import annotations

import math
import time
from collections.abc import Iterator

import pytest
import viser
from viser import _messages
from waiting import wait_for
from wsclient import WsClient

from app.access.guard import GuardLimits, MessageGuard, Refused, check_handshake, sanitize


@pytest.fixture(scope="module")
def server() -> Iterator[viser.ViserServer]:
    s = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield s
    s.stop()


def value(v):
    return {"value": v}


def test_sliders_and_numbers_clamp_to_their_range_and_refuse_non_numbers(server):
    """Numbers outside min/max are clamped (as the widget would); NaN, inf, bools, strings are refused."""
    slider = server.gui.add_slider("s", min=0.5, max=50.0, step=0.5, initial_value=10.0)
    count = server.gui.add_slider("n", min=2, max=12, step=1, initial_value=6)
    number = server.gui.add_number("x", 6.0, min=2.5, max=20.0)
    free = server.gui.add_number("free", 1.0)
    assert sanitize(slider, value(1e308)) == 50.0
    assert sanitize(slider, value(2**63)) == 50.0
    assert sanitize(slider, value(-1)) == 0.5
    assert sanitize(slider, value(12.25)) == 12.25
    assert sanitize(count, value(400)) == 12 and isinstance(sanitize(count, value(6.6)), int)
    assert sanitize(number, value(3000.0)) == 20.0
    assert sanitize(free, value(-1e9)) == -1e9
    for bad in (math.nan, math.inf, -math.inf, True, "12", None, [1.0]):
        with pytest.raises(Refused):
            sanitize(slider, value(bad))


def test_choices_take_only_their_options_and_checkboxes_only_bools(server):
    """Dropdowns and button groups take one of their options; a checkbox true or false; a button True."""
    dropdown = server.gui.add_dropdown("d", ("a", "b"), initial_value="a")
    group = server.gui.add_button_group("g", ("Play", "Pause"))
    box = server.gui.add_checkbox("c", True)
    button = server.gui.add_button("b")
    text = server.gui.add_text("t", "")
    assert sanitize(dropdown, value("b")) == "b" and sanitize(group, value("Pause")) == "Pause"
    assert sanitize(box, value(False)) is False and sanitize(button, value(True)) is True
    assert sanitize(text, value("hello")) == "hello"
    for handle, bad in (
        (dropdown, "bogus"),
        (dropdown, 1),
        (group, "Explode"),
        (box, "false"),
        (box, 0),
        (button, False),
        (text, "x" * 20_000),
    ):
        with pytest.raises(Refused):
            sanitize(handle, value(bad))


def test_only_value_may_be_set_and_only_on_live_enabled_inputs(server):
    """Any other property, a disabled or hidden control, a progress bar or an upload button: refused."""
    slider = server.gui.add_slider("s2", min=0.0, max=1.0, step=0.1, initial_value=0.5)
    for updates in ({"update_cb": []}, {"removed": True}, {"sync_cb": None}, {"value": 0.2, "min": -5}, []):
        with pytest.raises(Refused, match="only 'value'"):
            sanitize(slider, updates)
    off = server.gui.add_slider("off", min=0.0, max=1.0, step=0.1, initial_value=0.5, disabled=True)
    hidden = server.gui.add_slider("hid", min=0.0, max=1.0, step=0.1, initial_value=0.5, visible=False)
    bar = server.gui.add_progress_bar(10.0)
    upload = server.gui.add_upload_button("u")
    for handle, match in (
        (off, "disabled"),
        (hidden, "hidden"),
        (bar, "takes no value"),
        (upload, "takes no"),
    ):
        with pytest.raises(Refused, match=match):
            sanitize(handle, value(0.3))


@pytest.mark.parametrize(
    ("host", "origin", "ok"),
    [
        ("127.0.0.1:8080", "http://127.0.0.1:8080", True),
        ("localhost:8080", "http://localhost:8080", True),
        ("[::1]:8080", "http://[::1]:8080", True),
        ("192.168.1.5:8080", "http://192.168.1.5:8080", True),  # a classroom, by IP
        ("127.0.0.1:8080", None, True),  # not a browser
        ("127.0.0.1:8080", "http://evil.example", False),
        ("127.0.0.1:8080", "null", False),
        ("127.0.0.1:8080", "http://127.0.0.1:9999", False),  # another local page
        ("127.0.0.1:8080", "file://", False),
        ("evil.example:8080", "http://evil.example:8080", False),  # DNS rebinding
        ("lab.example.org", "https://lab.example.org", True),  # allowed by the proxy flag
    ],
)
def test_handshake_accepts_only_the_pages_own_origin_on_a_known_host(host, origin, ok):
    """A browser's Origin must be the page's own, and the page's Host an IP, a local name or allowed."""
    headers = {"Host": host} if origin is None else {"Host": host, "Origin": origin}
    limits = GuardLimits(allowed_origins=("https://lab.example.org",))
    assert (check_handshake(headers, limits, {"localhost"}) is None) is ok


def test_install_refuses_a_viser_it_was_not_written_for(server, monkeypatch):
    """On another viser the guard does not silently run without its hook: it says which to install."""
    monkeypatch.setattr(viser, "__version__", "9.0.0")
    with pytest.raises(RuntimeError, match=r"viser>=1\.1,<1\.2"):
        MessageGuard.install(server)


def test_uploads_are_capped_timed_out_and_go_only_to_upload_buttons(caplog):
    """Oversized, overfull, misdirected or unfinished uploads leave nothing behind; a proper one arrives."""
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        guard = MessageGuard.install(server, GuardLimits(upload_cap=1000, upload_timeout=0.5))
        button = server.gui.add_upload_button("Load")
        slider = server.gui.add_slider("s", min=0.0, max=1.0, step=0.1, initial_value=0.5)
        got: list[bytes] = []
        button.on_upload(lambda _: got.append(button.value.content))
        c = WsClient(f"ws://127.0.0.1:{server.get_port()}")
        uuid = button._impl.uuid
        start = _messages.FileTransferStartUpload
        part = _messages.FileTransferPart
        c.send(start(slider._impl.uuid, "t0", "x", "a/b", 0, 0))  # into a slider
        c.send(start(uuid, "t1", "big", "a/b", 1, 10_000))  # over the cap
        c.send(part(uuid, "t1", 0, b"z" * 10_000))  # (a page sends its parts anyway)
        c.send(start(uuid, "t5", "just over", "a/b", 1, 1001))
        c.send(start(uuid, "t2", "slow", "a/b", 2, 800))  # never finished
        c.send(part(uuid, "t2", 0, b"x" * 400))
        c.send(start(uuid, "t3", "liar", "a/b", 1, 10))  # more bytes than declared
        c.send(part(uuid, "t3", 0, b"y" * 500))
        c.send(start(uuid, "t4", "good", "a/b", 1, 5))
        c.send(part(uuid, "t4", 0, b"hello"))
        deadline = time.monotonic() + 5.0
        while (server.gui._current_file_upload_states or not got) and time.monotonic() < deadline:
            time.sleep(0.05)
        # The page is told that an upload refused at its start is over (viser's page would keep its
        # "Uploading" toast and a disabled button): every byte acknowledged, and the toast removed.
        wait_for(lambda: _closed_uploads(c) >= {"t1", "t5"}, 5.0, "the refused uploads closed on the page")
        c.close()
        assert _closed_uploads(c) == {"t0", "t1", "t5"}  # each refused at its start; t2-t4 began
        assert got == [b"hello"]
        assert isinstance(slider.value, float)
        assert not server.gui._current_file_upload_states and not guard.uploads_in_flight
        assert guard.refused == 4  # slider target, over the cap twice, the liar's part (not t1's part)
        # The reason names the button and the sizes (a recording given to Load settings said only
        # bytes), in bytes where the rounded sizes would read the same.
        assert "Load takes files of up to 1.0 kB; this file is 10.0 kB" in caplog.text
        assert "Load takes files of up to 1,000 bytes; this file is 1,001 bytes" in caplog.text
    finally:
        server.stop()


def test_a_page_cannot_crowd_out_another_pages_refused_upload():
    """The uploads refused at their start are remembered per page (their parts are dropped unlogged):
    one page's many refusals do not make another's remaining parts count as refusals, and an id
    longer than viser's is neither kept nor sent back."""
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        guard = MessageGuard.install(server, GuardLimits(upload_cap=1000))
        uuid = server.gui.add_upload_button("Load")._impl.uuid
        start, part = _messages.FileTransferStartUpload, _messages.FileTransferPart
        a, b = (WsClient(f"ws://127.0.0.1:{server.get_port()}") for _ in range(2))
        wait_for(lambda: len(server.get_clients()) == 2, 5.0, "two pages")
        b.send(start(uuid, "b1", "big", "a/b", 3, 3000))
        b.send(part(uuid, "b1", 0, b"x" * 1000))
        for i in range(20):  # (more than a page's refused uploads remembered, and the old bound of all)
            a.send(start(uuid, f"a{i}", "big", "a/b", 2, 2000))
        a.send(start(uuid, "z" * 100, "long id", "a/b", 2, 2000))
        wait_for(lambda: guard.refused == 22, 5.0, "22 refused starts")
        b.send(part(uuid, "b1", 1, b"x" * 1000))
        b.send(part(uuid, "b1", 2, b"x" * 1000))
        wait_for(lambda: _closed_uploads(a) >= {f"a{i}" for i in range(20)}, 5.0, "a's uploads closed")
        time.sleep(0.3)
        assert guard.refused == 22  # b's parts are dropped unlogged, after a's twenty refusals too
        assert _closed_uploads(b) == {"b1"}
        assert all(len(m.get("transfer_uuid", "")) < 100 for m in a.messages())  # (the long id: no answer)
        a.close()
        b.close()
    finally:
        server.stop()


def _closed_uploads(c: WsClient) -> set[str]:
    """Transfers the page was told are over: acknowledged in full, and their toast removed."""
    messages = c.messages()
    acked = {
        m["transfer_uuid"]
        for m in messages
        if m["type"] == "FileTransferPartAck" and m["transferred_bytes"] == m["total_bytes"] > 0
    }
    removed = {
        m["uuid"].removeprefix("upload-") for m in messages if m["type"] == "RemoveNotificationMessage"
    }
    return acked & removed


def test_every_upload_refused_at_its_start_is_told_on_its_page():
    """Each upload refused at its start gets a notice on its page naming the file and why, also the
    third at once refused while an earlier refusal's notice period runs (the guard tells a page of
    its refusals once per period)."""
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        MessageGuard.install(server, GuardLimits(upload_cap=1000, upload_timeout=30.0))
        uuid = server.gui.add_upload_button("Load")._impl.uuid
        start, part = _messages.FileTransferStartUpload, _messages.FileTransferPart
        c = WsClient(f"ws://127.0.0.1:{server.get_port()}")
        for tid in ("h1", "h2"):  # two uploads left halfway
            c.send(start(uuid, tid, f"{tid}.json", "a/b", 2, 800))
            c.send(part(uuid, tid, 0, b"x" * 400))
        c.send(start(uuid, "big", "big.json", "a/b", 10, 10_000))  # told: the period starts
        c.send(start(uuid, "third", "third.json", "a/b", 1, 10))  # refused within it
        wait_for(lambda: _closed_uploads(c) >= {"big", "third"}, 5.0, "both refused uploads ended")

        def told(name: str, why: str) -> bool:
            return any(name in body and why in body for body in _notices(c))

        wait_for(lambda: told("third.json", "at most two"), 5.0, lambda: f"the third's notice: {_notices(c)}")
        wait_for(lambda: told("big.json", "up to 1.0 kB"), 5.0, lambda: f"big.json's notice: {_notices(c)}")
        c.close()
    finally:
        server.stop()


def _notices(c: WsClient) -> list[str]:
    """The title and body of each notice the page was shown."""
    return [
        f"{m['props']['title']}: {m['props']['body']}"
        for m in c.messages()
        if m["type"] == "NotificationShowMessage"
    ]
