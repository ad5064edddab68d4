"""A view drives its parts through the same hooks: a part added to a view is drawn each pass, told
of presenter view and of the arm, of pages joining and leaving, and closed with the view."""

from __future__ import annotations

import threading

from waiting import wait_for
from wsclient import WsClient

from app.part import Frame, Part


class Recorder(Part):
    """A part that notes each hook it is called with."""

    def __init__(self) -> None:
        self.frames: list[Frame] = []
        self.calls: list[tuple] = []
        self.lock = threading.Lock()

    def draw(self, frame: Frame) -> None:
        with self.lock:
            self.frames.append(frame)

    def set_presenter(self, on: bool) -> None:
        self.calls.append(("presenter", on))

    def robot_changed(self, model) -> None:
        self.calls.append(("robot", model.n))

    def client_connected(self, client) -> None:
        self.calls.append(("joined", client.client_id))

    def client_left(self, client_id: int) -> None:
        self.calls.append(("left", client_id))

    def close(self) -> None:
        self.calls.append(("close",))


class Broken(Part):
    """A part whose every hook fails."""

    def draw(self, frame: Frame) -> None:
        raise RuntimeError("broken part")

    def set_presenter(self, on: bool) -> None:
        raise RuntimeError("broken part")


def test_a_part_added_to_a_view_gets_every_hook_and_a_broken_one_stops_nothing():
    from app.dashboard import Dashboard

    dash = Dashboard(port=0, verbose=False, playing=False)
    view = dash.view
    part = Recorder()
    view.parts[:0] = [Broken(), part]  # (before the others: their hooks still run after it fails)
    try:
        wait_for(lambda: part.frames and part.frames[-1].snap is not None, 30.0, "a frame with a snapshot")
        view.presenter.value = True  # (the checkbox's callback, as a click runs it)
        assert ("presenter", True) in part.calls and view.plots.view.presenter  # the others ran too
        c = WsClient(f"ws://127.0.0.1:{dash.server.get_port()}")
        wait_for(lambda: any(x[0] == "joined" for x in part.calls), 10.0, "the page joined")
        c.close()
        wait_for(lambda: any(x[0] == "left" for x in part.calls), 10.0, "the page left")
        with part.lock:
            frames = list(part.frames)
        assert any(f.plot for f in frames) and any(not f.plot for f in frames)  # plot passes are fewer
        view.presenter.value = False
    finally:
        dash.close()
    assert part.calls[-1] == ("close",)
