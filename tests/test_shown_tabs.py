"""The server draws only the tabs a page shows: what a page's report may say, and that the phase
plane (or the live charts) stops being sent while no page shows its tab and is sent again at once
when one opens it."""

from __future__ import annotations

import time

from viser import _messages
from waiting import wait_for
from wsclient import WsClient

from app.charts.shown_tabs import LONGEST_REPORT, parse
from app.view import PLOT_TABS
from smc_core.live import Play

KNOWN = frozenset(PLOT_TABS)


def test_a_report_is_a_json_list_naming_a_plot_tab_or_it_means_every_tab():
    assert parse('["Live plots"]', KNOWN) == {"Live plots"}
    assert parse('["Phase plane", "Zoom"]', KNOWN) == {"Phase plane"}  # (another panel's tab)
    for text in ("", "Live plots", '"Live plots"', '{"tab": "Tune"}', "[1, 2]", '["Zoom"]', "[]", "[", "nan"):
        assert parse(text, KNOWN) is None, text
    assert parse('["Live plots", "' + "x" * LONGEST_REPORT + '"]', KNOWN) is None


def _sends(handle, seconds: float = 1.2) -> bool:
    """Whether the server gives this chart new data within `seconds` (its props are what it sent)."""
    before = handle._impl.props.data
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if handle._impl.props.data is not before:
            return True
        time.sleep(0.05)
    return False


def test_a_chart_in_a_tab_no_page_shows_is_not_sent_until_a_page_opens_it(dash):
    """One page (a script speaking viser's protocol) reports the Live plots tab: the phase plane's
    data stop changing while the run plays and the time charts' go on; it reports the Phase plane:
    the phase plane is drawn again and the time charts stop; a report that is not one (garbage)
    counts as every tab. A page that has not reported gets everything."""
    view = dash.view
    dash.live.submit(Play())
    wait_for(lambda: view.phase.handle is not None and view.plots.handles, 30.0, "the charts")
    before = set(dash.server.get_clients())
    c = WsClient(f"ws://127.0.0.1:{dash.server.get_port()}")
    try:
        (client_id,) = wait_for(lambda: set(dash.server.get_clients()) - before, 10.0, "joined")
        box = wait_for(lambda: view.shown_tabs._boxes.get(client_id), 10.0, "its tabs box")
        phase, delta = view.phase.handle, view.plots.handles["delta"]
        assert _sends(phase) and _sends(delta)  # (not reported yet: every tab)

        def report(text: str, shown) -> None:
            c.send(_messages.GuiUpdateMessage(box._impl.uuid, {"value": text}))
            wait_for(lambda: view.shown_tabs.page(client_id) == shown, 10.0, f"report {text}")

        report('["Live plots"]', {"Live plots"})
        time.sleep(0.3)  # (a pass already under way)
        assert not _sends(phase) and _sends(delta)
        report('["Phase plane"]', {"Phase plane"})
        assert _sends(phase, 0.6)  # (at once: the next pass, not the next plot slot)
        time.sleep(0.3)
        assert not _sends(view.plots.handles["delta"]) and _sends(view.phase.handle)
        report("not a list", None)
        assert _sends(view.plots.handles["delta"]) and _sends(view.phase.handle)
        assert dash.guard.refused == 0  # (the box is the page's own, open to a watching page too)
    finally:
        c.close()
    wait_for(lambda: client_id not in view.shown_tabs._boxes, 10.0, "the page's box let go")
