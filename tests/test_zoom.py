"""A page's drag-zoom: what its box may say, and the detail it gets (every step, or bands that fit)."""

from __future__ import annotations

import time

import numpy as np
from viser._messages import GuiUpdateMessage
from waiting import wait_for
from wsclient import WsClient

from app.charts.zoom import DETAIL_POINTS, parse
from app.server.page_script import ZOOM_LABEL
from smc_core import SimConfig
from smc_core.live import Pause, Step
from smc_core.live.windows import detail_window
from smc_core.simulation import Simulation


def test_a_zoom_box_holds_a_chart_and_a_range_or_nothing():
    """ "tau 6.78 6.8" is a zoom; empty, unknown charts, reversed, negative, non-finite, too long
    or extra words are none (the box is the page's: anything else is ignored, never an error)."""
    assert parse("tau 6.78 6.8") == ("tau", 6.78, 6.8)
    assert parse("s 0 0.02") == ("s", 0.0, 0.02)
    for text in ("", "tau", "pid 1 2", "tau 2 1", "tau -1 2", "tau nan 2", "tau 1 inf", "tau 0 30",
                 "tau 1 2 3", "tau 1e999 2", "tau x y", "x" * 10_000):  # fmt: skip
        assert parse(text) is None, text


def test_the_detail_is_every_control_step_of_the_range_up_to_its_bound(model):
    """20 ms at 1 ms is its 21 rows, equal to the log; 5 s is bands of the power of two of steps
    that keeps it within DETAIL_POINTS rows, each band holding its steps' extremes."""
    sim = Simulation(SimConfig(duration=6.0, dt=1e-3), model)
    sim.advance(6000)
    log, t = sim.log, sim.log.array("t")
    w = detail_window(log, 3.0, 3.02, 1e-3, DETAIL_POINTS)
    rows = (t >= 3.0 - 1e-9) & (t <= 3.02 + 1e-9)
    assert int(w["stride"]) == 1 and np.array_equal(w["t"], t[rows])
    assert np.array_equal(w["tau"], log.array("tau")[rows])
    wide = detail_window(log, 0.5, 5.5, 1e-3, DETAIL_POINTS)
    assert int(wide["stride"]) == 4 and len(wide["t"]) <= DETAIL_POINTS
    assert wide["tau_hi"].max() == log.array("tau")[(t >= 0.5 - 1e-9) & (t <= 5.5 + 1e-9)].max()


FLOOD_CHARTS = ("tau", "s", "error", "delta", "estimate", "tau_ext")
"""The charts a flood of zooms cycles through (each ask a chart switch, the costliest zoom)."""


def test_a_burst_of_zooms_from_one_page_is_drawn_a_few_times_ending_on_the_newest(dash, monkeypatch):
    """50 zooms sent at once by one page, each on another chart, cost at most a few zoom
    computations, and the page's detail ends on the newest zoom (its chart and its range)."""
    live, zooms = dash.live, dash.view.zooms
    live.submit(Pause())
    wait_for(lambda: (s := live.snapshot()) is not None and s.status == "paused", 30.0, "paused")
    live.submit(Step(3000 - live.snapshot().runs[0].state.step))
    wait_for(lambda: live.snapshot().runs[0].state.step == 3000, 30.0, "stepped to 3 s")
    calls: list[tuple[float, float]] = []
    detail_windows = live.detail_windows

    def counted(t0: float, t1: float, points: int):
        calls.append((t0, t1))
        return detail_windows(t0, t1, points)

    monkeypatch.setattr(live, "detail_windows", counted)
    page = WsClient(f"ws://127.0.0.1:{dash.server.get_port()}")
    try:

        def zoom_box() -> str | None:
            for m in page.messages():
                if m.get("type") == "GuiTextMessage" and m.get("props", {}).get("label") == ZOOM_LABEL:
                    return str(m["uuid"])
            return None

        box = wait_for(zoom_box, 20.0, "the page's zoom box")
        (client_id,) = dash.server.get_clients()
        asks = [f"{FLOOD_CHARTS[i % 6]} {0.5 + 0.01 * i:.6f} {2.5 + 0.01 * i:.6f}" for i in range(50)]
        for text in asks:
            page.send(GuiUpdateMessage(box, {"value": text}))
        newest = parse(asks[-1])

        def shown():
            detail = zooms._details.get(client_id)
            return detail is not None and detail.drawn is not None and detail.drawn[1] == newest

        wait_for(shown, 20.0, lambda: f"the newest zoom drawn ({len(calls)} computed)")
        time.sleep(1.0)  # (nothing more is computed once it is drawn: the run is paused)
        assert shown() and zooms.detail(client_id).view.charts == (newest[0],)
        assert calls[-1] == newest[1:]
        assert len(calls) <= 5, f"{len(calls)} zoom computations for {len(asks)} asks"
    finally:
        page.close()
        wait_for(lambda: not dash.server.get_clients(), 20.0, "the page left")
