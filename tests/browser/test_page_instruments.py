"""The instruments in a real browser: push the arm, scrub the run, pin a run, read the phase plane."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from geometry import project
from waiting import scaled, wait_for

from app.charts.phase import AGES, CORE, SCALES
from smc_core.live import Pause, Play, Reset, Step


def _client(ui):
    return next(iter(ui.dash.server.get_clients().values()))


def _canvas_rect(ui) -> list[float]:
    """The 3-D canvas's [left, top, width, height] in CSS px (the largest canvas outside the charts)."""
    return ui.js(
        """() => { const r = [...document.querySelectorAll('canvas')].filter((c) => !c.closest('.uplot'))
                     .map((c) => c.getBoundingClientRect()).sort((a, b) => b.width - a.width)[0];
                   return [r.left, r.top, r.width, r.height]; }"""
    )


def _within(predicate, seconds: float) -> bool:
    """Whether predicate() holds within `seconds` (scaled as every wait is); no failure if not."""
    deadline = time.monotonic() + scaled(seconds)
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.01)
    return False


def _paused_at(ui, t: float):
    ui.dash.live.submit(Pause())
    ui.wait_snapshot(lambda s: s.status == "paused", what="paused")
    snap = ui.dash.live.snapshot()
    if snap.t_end < t:
        ui.dash.live.submit(Step(round((t - snap.t_end) / snap.settings.config.dt)))
        snap = ui.wait_snapshot(lambda s: s.t_end >= t - 1e-9, what=f"at t = {t}")
    return snap


def test_ctrl_drag_on_an_end_effector_pushes_the_arm_and_draws_the_force(ui):
    """Ctrl-drag the grey ball at the USOSMO-SMC arm's end effector upwards while the run steps:
    the log records a nonzero tau_ext and the scene shows the red force arrow; letting go ends it."""
    ui.dash.live.submit(Reset())
    snap = _paused_at(ui, 1.0)
    run = next(r for r in snap.runs if r.name == "usosmo")
    arm = ui.dash.view.scene._arms["usosmo"]
    page = ui.page
    # Software WebGL may draw the paused arms late on a busy machine: a drag that found no ball is
    # let go and made again, from the camera as the page has it then (at most three tries).
    for _attempt in range(3):
        time.sleep(1.0)  # the page draws the paused arms
        ee_world = np.asarray(run.ee) + arm.offset
        left, top, width, height = _canvas_rect(ui)
        cam = _client(ui).camera
        x, y = project(ee_world, cam.position, cam.look_at, width / height, cam.fov)
        px, py = left + (x + 1) / 2 * width, top + (1 - y) / 2 * height
        page.keyboard.down("Control")
        page.mouse.move(px, py)
        page.mouse.down()
        for i in range(1, 9):
            page.mouse.move(px, py - 6 * i)
            time.sleep(0.05)
        if _within(lambda: ui.dash.live.pushing, 10.0):
            break
        page.mouse.up()
        page.keyboard.up("Control")
    try:
        wait_for(lambda: ui.dash.live.pushing, 10.0, "the push arrived")
        ui.dash.live.submit(Step(300))
        snap = ui.wait_snapshot(lambda s: s.t_end >= 1.3 - 1e-9, what="stepped while pushed")
        rows = ui.dash.live.logs()["usosmo"].array("tau_ext")
        assert np.abs(rows[-300:]).max() > 0.1
        assert np.linalg.norm(next(r for r in snap.runs if r.name == "usosmo").push_force) > 0.5
        wait_for(lambda: arm.arrow.visible, 5.0, "the force arrow is drawn")
    finally:
        page.mouse.up()
        page.keyboard.up("Control")
    wait_for(lambda: not ui.dash.live.pushing, 10.0, "let go")
    ui.dash.live.submit(Step(2))
    wait_for(lambda: not arm.arrow.visible, 5.0, "the arrow is gone")


def test_scrubbing_the_timeline_moves_the_arms_to_the_logged_state(ui):
    """Typing an instant into the timeline (paused) shows that step: the drawn joint angles are the
    log's at that t, and the status says it is a replay."""
    snap = _paused_at(ui, 2.0)

    def follows() -> bool:  # the page's timeline shows where the run is (the render thread set it)
        text = ui.number_value("Timeline t [s]")
        return text not in (None, "") and abs(float(text) - snap.t_end) < 5e-4

    wait_for(follows, 10.0, "the timeline at the run's instant")
    time.sleep(0.5)  # no update of the timeline is on its way to the page any more

    snap = ui.scrub_to("0.75")
    assert snap, (ui.number_value("Timeline t [s]"), ui.dash.view.instruments.timeline.value)
    arm = ui.dash.view.scene._arms["usosmo"]
    logged = tuple(ui.dash.live.logs()["usosmo"].array("q")[750].tolist())
    wait_for(lambda: arm.last_q == logged, 5.0, "the arm drawn at the logged q")
    assert "replay" in ui.wait_js("(H) => H.status()?.includes('replay') && H.status()")
    ui.click_button("Resume from here")
    ui.wait_snapshot(lambda s: not s.scrubbing and s.playing, what="running from t = 0.75")
    assert ui.dash.live.snapshot().t_end < 1.9


def test_a_pinned_run_is_drawn_in_the_torque_chart(ui):
    ui.dash.live.submit(Play())
    ui.wait_snapshot(lambda s: s.t_end > 1.5 and s.status == "running", what="running")
    ui.click_button("Pin this run")
    ui.wait_snapshot(lambda s: s.pinned_at is not None, what="pinned")
    ui.dash.live.submit(Reset())
    counts = ui.wait_js(
        """(H) => { const e = H.chart("Torques"); if (!e) return null;
             const s = e.chart.series, d = e.chart.data;
             const pinned = s.map((x, i) => [x.label || '', i]).filter(([l]) => l.includes('pinned'));
             if (!pinned.length) return null;
             const i = pinned[0][1];
             const n = d[i].filter((v) => Number.isFinite(v)).length;
             return n > 10 ? [pinned.length, n] : null; }""",
        timeout=20.0,
    )
    assert counts[0] >= 1
    ui.click_button("Unpin")
    ui.wait_snapshot(lambda s: s.pinned_at is None, what="unpinned")


def test_the_phase_planes_points_lie_near_the_sliding_line_once_s_is_small(ui):
    """Once the 5 s trail starts after the reaching phase (t > 5.6 s), the USOSMO-SMC's states drawn
    in the phase plane (read back from the chart and mapped back to e, ė) have |s| = |ė + β e|
    below 1e-3 rad/s (it reaches |s| < 0.03 by 0.35 s)."""
    ui.dash.live.submit(Play())
    ui.wait_snapshot(lambda s: s.t_end > 5.6, timeout=30.0, what="past 5.6 s")
    ui.select_tab("Phase plane")
    data = ui.wait_js(
        """(H) => { const e = H.chart("Phase plane"); if (!e || e.chart.data[0].length < 20) return null;
             return e.chart.data.map((a) => Array.from(a, (v) => (Number.isFinite(v) ? v : null))); }""",
        timeout=20.0,
    )
    ui.select_tab("Live plots")
    kind, half = SCALES[ui.dash.view.phase.scale.value]
    assert kind == "symlog"
    beta = 10.0
    x = np.array(data[0])
    names = [r.name for r in ui.dash.live.snapshot().runs]
    per = len(AGES) + 1  # each controller's series: the ages of its trail, then now
    first = 1 + per * names.index("usosmo")
    for series in data[first : first + per]:
        y = np.array([np.nan if v is None else v for v in series])
        ok = np.isfinite(y)
        e = CORE * np.sinh(x[ok] * math.asinh(half / CORE))
        e_dot = beta * CORE * np.sinh(y[ok] * math.asinh(half / CORE))
        assert ok.any() and np.abs(e_dot + beta * e).max() < 1e-3, np.abs(e_dot + beta * e).max()


def test_nothing_the_page_sent_was_refused(ui):
    """The drag, the timeline and the buttons passed the guard."""
    assert ui.dash.guard.refused == 0


@pytest.fixture(autouse=True, scope="module")
def _running_again(ui):
    yield
    ui.dash.live.submit(Play())


SHARED_CHART = """(H, t) => { const e = H.charts().find((x) => !x.chart.series[0].smcDetail
                     && (x.chart.root.querySelector('.u-title')?.textContent || '').startsWith(t));
                   e.chart.root.scrollIntoView({block: 'center'});
                   const r = e.chart.over.getBoundingClientRect();
                   return [r.left, r.top, r.width, r.height]; }"""
"""The plot area of the shared chart whose title starts so, scrolled into view: [left, top, w, h]."""


def _drag_zoom(ui, title: str, start: float, end: float) -> None:
    """Drag the mouse across a chart from `start` to `end` of its plot's width (uPlot's drag-zoom)."""
    left, top, width, height = ui.js(SHARED_CHART, title)
    y = top + height / 2
    ui.page.mouse.move(left + start * width, y)
    ui.page.mouse.down()
    ui.page.mouse.move(left + (start + end) / 2 * width, y, steps=4)
    ui.page.mouse.move(left + end * width, y, steps=4)
    ui.page.mouse.up()
    time.sleep(0.5)


def test_a_drag_zoom_to_20_ms_gives_that_page_every_control_step(ui):
    """Paused at 7 s, two drag-zooms on the torque chart (the 5 s window, then a sliver of it) narrow
    it to tens of milliseconds; the page then gets a Zoom panel of its own whose SMC torque is every
    control step of the zoomed range, drawn as held steps, equal to the log; a double-click zooms
    out and the panel goes."""
    _paused_at(ui, 7.0)
    ui.wait_js("(H) => H.chart('Torques') && H.chart('Torques').chart.data[0].length > 40", timeout=20.0)
    _drag_zoom(ui, "Torques", 0.40, 0.50)  # 0.5 s of the 5 s window
    _drag_zoom(ui, "Torques", 0.30, 0.34)  # then 4 % of it: 20 ms
    client_id = _client(ui).client_id
    detail = ui.wait_js(
        """(H) => { const e = H.charts().find((x) => x.chart.series[0].smcDetail); if (!e) return null;
             const u = e.chart, x = Array.from(u.data[0]);
             const lines = u.series.map((s, i) => [s.label, i])
               .filter(([l]) => l !== 'band' && l !== 't [s]');
             const [label, i] = lines[0];
             return x.length > 10 ? {x, tau: Array.from(u.data[i]), label} : null; }""",
        timeout=20.0,
    )
    zoom = ui.dash.view.zooms._details[client_id].request
    assert zoom[0] == "tau" and 0.005 < zoom[2] - zoom[1] < 0.1, zoom
    assert detail["label"] == "SMC τ₁"
    x, tau = np.array(detail["x"]), np.array(detail["tau"])
    # Held steps: each sample twice (at its instant and just before the next), then the last once.
    samples_t, samples_tau = x[0::2], tau[0::2]
    assert np.all(tau[1::2] == tau[0:-1:2])
    log = next(r for r in ui.dash.live.export_logs() if r.controller == "smc")
    t = log.array("t")
    rows = (t >= samples_t[0] - 1e-9) & (t <= samples_t[-1] + 1e-9)
    assert rows.sum() == len(samples_t) >= 5  # every control step of the range, none skipped
    assert np.array_equal(samples_tau, log.array("tau")[rows, 0].astype(np.float32))
    left, top, width, height = ui.js(SHARED_CHART, "Torques")
    ui.page.mouse.dblclick(left + width / 2, top + height / 2)
    wait_for(lambda: ui.dash.view.zooms.detail(client_id) is None, 10.0, "the detail closed on zooming out")


def test_the_timeline_box_shows_the_instant_typed_into_it(ui):
    """Paused, typing 2.5 into the timeline's box replays t = 2.5 s, and the box then reads 2.5
    (it read "2": the echo of the partial entry was never corrected, the value held being 2.5)."""
    _paused_at(ui, 4.0)
    time.sleep(0.5)

    assert ui.scrub_to("2.5")
    ui.wait_js("(H) => H.numberInput('Timeline t [s]')?.value === '2.5'", timeout=10.0)
    ui.dash.live.submit(Play())
