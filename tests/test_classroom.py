"""Classroom roles: a watching page cannot change the run; the presenter key makes it drive."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from viser import _messages
from waiting import wait_for
from wsclient import WsClient

from app.access.classroom import is_loopback
from app.dashboard import Dashboard


@pytest.fixture(scope="module")
def classroom() -> Iterator[Dashboard]:
    d = Dashboard(port=0, verbose=False, playing=False, classroom=True)
    assert d.classroom is not None
    d.classroom.local_drives = False  # the test's clients are on this machine: make them watch
    wait_for(lambda: d.live.snapshot() is not None, 30.0, "first snapshot")
    yield d
    d.close()


def _update(uuid: str, value) -> _messages.GuiUpdateMessage:
    return _messages.GuiUpdateMessage(uuid, {"value": value})


def test_a_watcher_changes_nothing_until_it_enters_the_key(classroom):
    dash = classroom
    before = set(dash.server.get_clients())
    c = WsClient(f"ws://127.0.0.1:{dash.server.get_port()}")
    try:
        joined = wait_for(lambda: set(dash.server.get_clients()) - before, 10.0, "joined")
        (client_id,) = joined  # (the first client's id is 0: not a truthy value to wait for)
        box = wait_for(lambda: dash.classroom.key_boxes.get(client_id), 10.0, "its key box")
        beta = dash.view.controls.sliders["beta"]
        start = dash.view.controls.applied.config.smc.beta
        refused = dash.guard.refused
        c.send(_update(beta._impl.uuid, start + 5.0))
        wait_for(lambda: dash.guard.refused > refused, 10.0, "the watcher's change refused")
        assert dash.view.controls.applied.config.smc.beta == start and beta.value == start
        c.send(_update(box._impl.uuid, "not-the-key"))
        wait_for(lambda: box.value == "not-the-key", 10.0, "the key box takes text")
        assert not dash.classroom.may_drive(client_id)
        c.send(_update(box._impl.uuid, dash.classroom.key))
        wait_for(lambda: dash.classroom.may_drive(client_id), 10.0, "the key makes it drive")
        c.send(_update(beta._impl.uuid, start + 5.0))
        wait_for(
            lambda: dash.view.controls.applied.config.smc.beta == start + 5.0, 10.0, "the driver's change"
        )
    finally:
        c.close()


def test_pages_on_this_machine_drive_and_others_watch():
    assert is_loopback("127.0.0.1") and is_loopback("::1") and is_loopback("::ffff:127.0.0.1")
    assert not is_loopback("192.168.1.20") and not is_loopback("?")


def test_a_watchers_hotkeys_are_greyed_and_refused(classroom):
    """Space, N, R and K are commands of the shared panel: a watching page gets them greyed out,
    and a trigger it sends anyway (Play here) changes nothing."""
    dash = classroom
    play = next(
        uuid for uuid, h in dash.server.gui._command_handle_from_uuid.items() if "Play" in h._impl.props.label
    )
    before = set(dash.server.get_clients())
    c = WsClient(f"ws://127.0.0.1:{dash.server.get_port()}")
    try:
        wait_for(lambda: set(dash.server.get_clients()) - before, 10.0, "joined")
        greyed = lambda: any(  # noqa: E731
            m.get("type") == "CommandUpdateMessage"
            and m["uuid"] == play
            and m["updates"] == {"disabled": True}
            for m in c.messages()
        )
        wait_for(greyed, 10.0, "the Play hotkey greyed out on the watcher")
        refused = dash.guard.refused
        c.send(_messages.CommandTriggerMessage(play))
        wait_for(lambda: dash.guard.refused > refused, 10.0, "the trigger refused")
        assert dash.live.snapshot().status == "paused"
    finally:
        c.close()


def test_a_watchers_page_down_does_not_step_the_lesson(classroom):
    """The presenter's remote keys (PageDown, PageUp) step the lesson on a driving page only: a
    watcher's PageDown is refused and the lesson stays on its step."""
    dash = classroom
    lessons = dash.view.lessons
    assert lessons.go(lessons.lessons[0], 0)
    lessons._moved = 0.0  # (long ago: no press is held back as a repeat)
    down = lessons.keys["Next ▶"]._impl.uuid
    before = set(dash.server.get_clients())
    c = WsClient(f"ws://127.0.0.1:{dash.server.get_port()}")
    try:
        wait_for(lambda: set(dash.server.get_clients()) - before, 10.0, "joined")
        refused = dash.guard.refused
        c.send(_messages.CommandTriggerMessage(down))
        wait_for(lambda: dash.guard.refused > refused, 10.0, "the watcher's PageDown refused")
        assert lessons.index == 0
    finally:
        c.close()
        lessons.leave()


def test_wrong_keys_are_limited_per_page(classroom):
    """Six hex digits are 16.7 million keys: after five wrong ones a minute, a page's key is not
    even checked, the right key included, until the minute is over."""
    from app.access.classroom import MAX_TRIES

    dash = classroom
    before = set(dash.server.get_clients())
    c = WsClient(f"ws://127.0.0.1:{dash.server.get_port()}")
    try:
        (client_id,) = wait_for(lambda: set(dash.server.get_clients()) - before, 10.0, "joined")
        box = wait_for(lambda: dash.classroom.key_boxes.get(client_id), 10.0, "its key box")
        for i in range(MAX_TRIES):
            c.send(_update(box._impl.uuid, f"wrong{i}"))
            # Each counted before the next is sent (a callback reads the box as it is by then).
            wait_for(
                lambda i=i: len(dash.classroom._tries.get(client_id, ())) == i + 1, 10.0, "the try counted"
            )
        c.send(_update(box._impl.uuid, dash.classroom.key))
        line = dash.classroom._lines[client_id]
        wait_for(lambda: "Too many wrong keys" in line.content, 10.0, "the right key not even checked")
        assert not dash.classroom.may_drive(client_id)
    finally:
        c.close()
        dash.classroom._tries.clear()  # (the other tests' pages share the address's budget)


def test_typing_the_key_with_a_typo_spends_one_try_not_one_per_keystroke(classroom):
    """The box sends each keystroke: its first characters are no try, one wrong whole key is one,
    and after mending the typo the right key drives (a page had been locked out by its own typing)."""
    dash = classroom
    key = dash.classroom.key
    before = set(dash.server.get_clients())
    c = WsClient(f"ws://127.0.0.1:{dash.server.get_port()}")
    try:
        (client_id,) = wait_for(lambda: set(dash.server.get_clients()) - before, 10.0, "joined")
        box = wait_for(lambda: dash.classroom.key_boxes.get(client_id), 10.0, "its key box")
        typo = key[:-1] + ("0" if key[-1] != "0" else "1")
        for typed in [key[:i] for i in range(1, len(key))] + [typo, key[:-1], key]:
            c.send(_update(box._impl.uuid, typed))
            wait_for(lambda typed=typed: box.value == typed, 10.0, "the key box takes the keystroke")
        wait_for(lambda: dash.classroom.may_drive(client_id), 10.0, "the right key drives")
        assert len(dash.classroom._tries.get(client_id, ())) <= 1  # the typo alone, on this page
    finally:
        c.close()
        dash.classroom._tries.clear()


def test_a_key_typed_while_the_page_is_still_being_greyed_is_not_lost(classroom, monkeypatch):
    """A page may send the key as soon as its box is listed, while the server still greys its
    controls: the key is heard (the box's callback comes before the box is listed), and drives."""
    import threading
    import time

    dash = classroom
    listed = threading.Event()
    greying = dash.classroom._send_disabled

    def slow(client, inputs, disabled):  # greying that takes long, as on a loaded server
        if disabled:
            listed.set()
            time.sleep(1.0)
        greying(client, inputs, disabled)

    monkeypatch.setattr(dash.classroom, "_send_disabled", slow)
    before = set(dash.server.get_clients())
    c = WsClient(f"ws://127.0.0.1:{dash.server.get_port()}")
    try:
        (client_id,) = wait_for(lambda: set(dash.server.get_clients()) - before, 10.0, "joined")
        assert listed.wait(10.0)  # the greying has started: the box is listed by now
        box = dash.classroom.key_boxes[client_id]
        c.send(_update(box._impl.uuid, dash.classroom.key))
        wait_for(lambda: dash.classroom.may_drive(client_id), 10.0, "the key heard")
    finally:
        c.close()
        dash.classroom._tries.clear()
