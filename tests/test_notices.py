"""A run that cannot keep its speed says so on its pages, and takes the notice down once it keeps up."""

from __future__ import annotations

from types import SimpleNamespace

from app.text.notices import BEHIND_SECONDS, Notices


class _Note:
    def __init__(self, text: str) -> None:
        self.text, self.removed = text, False

    def remove(self) -> None:
        self.removed = True


class _Client:
    def __init__(self, client_id: int) -> None:
        self.client_id, self.notes = client_id, []

    def add_notification(self, title, body, **_) -> _Note:
        self.notes.append(_Note(body))
        return self.notes[-1]


def _snap(rtf: float, speed: float = 1.0, status: str = "running"):
    return SimpleNamespace(rtf=rtf, status=status, settings=SimpleNamespace(speed=speed))


def test_a_run_behind_its_speed_is_told_after_a_while_and_untold_when_it_keeps_up():
    clients = {1: _Client(1)}
    notices = Notices(SimpleNamespace(get_clients=lambda: clients), live=None)
    notices.pace(_snap(0.93), 0.0)
    notices.pace(_snap(0.93), BEHIND_SECONDS - 0.1)
    assert not clients[1].notes  # (a moment's lag, say after Play, says nothing)
    notices.pace(_snap(0.93), BEHIND_SECONDS + 0.1)
    (note,) = clients[1].notes
    assert "1× real time" in note.text and "0.93×" in note.text
    late = _Client(2)
    clients[2] = late
    notices.client_connected(late)  # a page that joins meanwhile is told too
    assert len(late.notes) == 1
    notices.pace(_snap(0.98), 10.0)  # (between the two thresholds: still up)
    assert not note.removed
    notices.pace(_snap(1.0), 11.0)
    assert note.removed and late.notes[0].removed


def test_a_run_as_fast_as_possible_or_at_half_speed_on_time_is_never_behind():
    clients = {1: _Client(1)}
    notices = Notices(SimpleNamespace(get_clients=lambda: clients), live=None)
    for t in range(10):
        notices.pace(_snap(3.7, speed=float("inf")), float(t))
        notices.pace(_snap(0.5, speed=0.5), float(t))
        notices.pace(_snap(0.0, status="paused"), float(t))
    assert not clients[1].notes
