"""The dashboard in a real browser: it renders, every control is there and drives the LiveRun.

One dashboard and one headless Chromium page serve the whole module (see conftest.py); tests that
change settings put the defaults back (the `restore` fixture), so their order does not matter.
Run with `.venv/bin/python -m pytest tests/browser -q`; skipped when /usr/bin/chromium is missing.
"""

from __future__ import annotations

import json
import re
import time
from pathlib import Path

import numpy as np
import pytest
from waiting import scaled, wait_for

from app.view import OPTIONS_TITLE

if not Path("/usr/bin/chromium").exists():
    pytest.skip("needs Debian's chromium at /usr/bin/chromium", allow_module_level=True)
pytest.importorskip("playwright.sync_api")


DELTA_TITLE = "δ̂ (dashed) against true δ"
CHART_TITLES = (
    DELTA_TITLE,
    "Observer error |δ − δ̂| [rad/s²], log scale",
    "Torques τ [N m]",
    "Tracking error |φ − φ_d| [rad], log scale",
)
TABS = {
    "Controller": (
        "β slope",
        "Γ reaching",
        "ρ switching",
        "δ bound (SMC)",
        "φ_b layer",
        "λ₁ super-twisting",
        "λ₂ super-twisting",
        "Switching ψ(s)",
    ),
    "Observer": ("π₁ observer", "π₂ observer", "α observer"),
    "Plant": (
        "k_d disturbance",
        "u model error",
        "f_c Coulomb",
        "f_v viscous",
        "Friction f_r",
        "τ_a actuator lag",  # (in its folder REAL_ARM, which the test opens)
        "τ_max limit × effort",  # (a multiple of the URDF's effort limits, not N m)
        "k_τ delay [control periods]",
        "b encoder [bits]",
        "σ_q position noise",
        "Measured velocity v_meas",
        "f_cut velocity filter",
        "seed of the noise",
    ),
    "Lessons": ("Lesson", "Preset"),
}
"""The control panel's tabs (one row) and what each shows."""
PLOT_TABS = {
    "Live plots": ("Plot window", "Joints", "Hold y scales"),
    "Phase plane": ("Phase joint", "Phase scale"),
    "Landscape": ("x parameter", "Metric"),
    "Tune": ("Minimise (x)", "Candidates"),
}
"""The plot panel's tabs."""
MAIN_LABELS = (
    "Robot",
    "Presenter view",
    "Run",
    "Step by",
    "Controller",
    "Speed",
    "dt (control period)",
    "Task",
    "Loop the 20 s task",
    "Timeline t [s]",
    "Replay",
    "Compare",
    "Plot window",
    "Joints",
    "Hold y scales",
)
DROPDOWNS = {
    "Controller": [
        "Compare SMC and USOSMO-SMC",
        "All four",
        "SMC and STA-SMC",
        "SMC and CTC-PD",
        "USOSMO-SMC and STA-SMC",
        "USOSMO-SMC and CTC-PD",
        "STA-SMC and CTC-PD",
        "SMC (eq. 12)",
        "USOSMO-SMC (eq. 9)",
        "Super-twisting SMC",
        "Computed-torque PD",
    ],
    "Speed": ["0.25×", "0.5×", "1×", "2×", "as fast as possible"],
    "dt (control period)": ["0.1 ms", "0.2 ms", "0.5 ms", "1 ms", "2 ms", "5 ms"],
    "Task": ["Cartesian path (IK)", "Joint sinusoids (no IK)"],
    "Step by": ["1 control step", "10 ms", "100 ms"],
}
BUTTONS = ("Play", "Pause", "Step", "Reset", "Download CSV")
REAL_ARM = "Real arm: motor, delay, sensors"
"""The Plant tab's folder of the real arm's effects (collapsed at first)."""
FOLDERS = (OPTIONS_TITLE, "Live metrics", "Equations being simulated", "Export")
# Max |δ| over the δ chart's true-δ series, on the points at or after simulated time `since`
# (all points if `since` is null, or if the run looped back to t = 0 after `since`).
DELTA_STATS = """(H, since) => {
  const e = H.chart(TITLE);
  if (!e) return null;
  const d = e.chart.data, x = d[0];
  let xmax = -Infinity;
  for (const v of x) xmax = Math.max(xmax, v);
  const all = since === null || xmax < since;
  let max = 0, n = 0;
  for (let i = 1; i < d.length; i++) {
    if (!/^δ[₀-₉]+$/.test(e.chart.series[i].label)) continue;
    for (let k = 0; k < x.length; k++) {
      if (all || x[k] >= since) { max = Math.max(max, Math.abs(d[i][k])); n++; }
    }
  }
  return {max, n, xmax, len: x.length, createCount: e.createCount};
}""".replace("TITLE", json.dumps(DELTA_TITLE))


# Whether every chart's x axis spans its data (viser's client keeps a chart's x range across data
# updates; a chart reshaped in place had kept the old chart's range).
X_FOLLOWS = """(H, n) => {
  const c = H.charts().filter((e) => e.chart.root.getClientRects().length);
  if (c.length < (n || 4)) return false;
  return c.every((e) => {
    const x = e.chart.data[0], s = e.chart.scales.x;
    if (x.length < 10) return false;
    const span = x[x.length - 1] - x[0];
    return Math.abs(s.min - x[0]) < 0.05 * span && Math.abs(s.max - x[x.length - 1]) < 0.05 * span;
  });
}"""


def status_t(text: str | None) -> float:
    """The simulation time printed on the status line."""
    m = re.search(r"t =\s*([0-9.]+) s", text or "")
    assert m, f"no time on the status line {text!r}"
    return float(m.group(1))


def test_page_loads_and_scene_renders(ui):
    """The page draws the two arms (thousands of triangles, frames advancing) and a live "running" status."""
    ui.wait_js("() => window.__viserTestpoints?.rendererInfo?.render?.triangles > 2000", timeout=30.0)
    frame = ui.js("() => window.__viserTestpoints.rendererInfo.render.frame")
    ui.wait_js("(H, f) => window.__viserTestpoints.rendererInfo.render.frame >= f + 3", frame, timeout=15.0)
    text = ui.wait_js("(H) => H.status()?.startsWith('running') && H.status()", timeout=10.0)
    t0 = status_t(text)
    ui.wait_js(
        "(H, t0) => { const m = /t =\\s*([0-9.]+) s/.exec(H.status() || ''); return m && +m[1] > t0 + 0.2; }",
        t0,
        timeout=10.0,
    )
    assert ui.dash.live.snapshot().status == "running"
    assert ui.page_errors == []


def test_every_control_is_present(ui):
    """Every control, tab, dropdown option, button, folder and chart of the panel is in the page."""
    labels = ui.wait_js(
        "(H, want) => want.every((l) => H.labels().includes(l)) && H.labels()", list(MAIN_LABELS), 10.0
    )
    assert set(MAIN_LABELS) <= set(labels)
    tabs = ui.js("(H) => H.tabs().map((t) => [t.title, Math.round(t.getBoundingClientRect().top)])")
    assert [title for title, _ in tabs] == [*TABS, *PLOT_TABS]
    assert len({top for title, top in tabs if title in TABS}) == 1, tabs  # the control tabs on one row
    for label, options in DROPDOWNS.items():
        assert ui.dropdown_options(label) == options, label
    assert (
        ui.js("(H) => document.getElementById(H.label('Controller').htmlFor).value")
        == "Compare SMC and USOSMO-SMC"
    )
    assert ui.js("(H) => document.getElementById(H.label('Loop the 20 s task').htmlFor).checked") is True
    for text in BUTTONS:
        assert ui.js("(H, t) => H.buttons(t).length", text) == 1, text
    body = ui.js("() => document.body.textContent")
    for folder in FOLDERS:
        assert folder in body, folder
    titles = ui.wait_js(
        "(H, n) => H.charts().length >= n && H.charts().map((e) => e.chart.root.querySelector('.u-title')"
        "?.textContent || '')",
        len(CHART_TITLES),
        timeout=20.0,
    )
    for prefix in CHART_TITLES:
        assert sum(t.startswith(prefix) for t in titles) == 1, (prefix, titles)

    from app.controls.choices import PRESETS, SLIDERS

    specs = {p.title: p for p in SLIDERS}
    for tab, tab_labels in TABS.items():
        ui.select_tab(tab)
        if tab == "Plant":
            ui.open_folder(REAL_ARM)
        shown = ui.wait_js(
            "(H, want) => { const v = H.visibleLabels(); return want.every((l) => v.includes(l)) && v; }",
            tab_labels,
        )
        others = {lab for t, ls in TABS.items() if t != tab for lab in ls}
        assert not others & set(shown), f"tab {tab!r} also shows {others & set(shown)}"
        for label in tab_labels:
            if label not in specs:
                continue
            spec = specs[label].spec
            thumb = ui.js(
                "(H, t) => { const s = H.row(t)?.querySelector('[role=slider]'); return s && "
                "[+s.getAttribute('aria-valuemin'), +s.getAttribute('aria-valuemax'), "
                "+s.getAttribute('aria-valuenow')]; }",
                label,
            )
            assert thumb is not None, f"no slider in the row {label!r}"
            default = float(ui.dash.view.controls.sliders[specs[label].name].value)
            assert thumb[:2] == [spec.lo, spec.hi], label
            assert thumb[2] == pytest.approx(default, abs=spec.step), label
            assert ui.number_value(label) not in (None, ""), label
    assert ui.js("(H) => document.getElementById(H.label('Friction f_r').htmlFor) !== null")
    assert ui.dropdown_options("Preset") == list(PRESETS)
    for text in ("Apply preset", "Reset to defaults"):
        assert ui.js("(H, t) => H.buttons(t).length", text) == 1, text
    ui.select_tab("Plant")
    assert ui.js("(H) => document.getElementById(H.label('Friction f_r').htmlFor).checked") is True
    ui.select_tab("Controller")
    ui.select_tab("Landscape")
    ui.wait_js("(H, want) => want.every((l) => H.visibleLabels().includes(l))", PLOT_TABS["Landscape"])
    ui.select_tab("Live plots")
    ui.open_folder(OPTIONS_TITLE)
    ui.wait_js("(H, want) => want.every((l) => H.visibleLabels().includes(l))", PLOT_TABS["Live plots"])
    assert ui.dropdown_options("Plot window") == ["0.1 s (every step at dt ≥ 1 ms)", "1 s", "5 s", "20 s"]
    assert ui.dropdown_options("Joints") == ["all", "1 joint1", "2 joint2", "3 joint3"]


def test_slider_changes_simulation_and_plots(restore):
    """Typing k_d = 3 into its slider reaches the running simulation and makes the plotted |δ| grow."""
    ui = restore
    ui.select_tab("Plant")
    ui.wait_js("(H, n) => H.charts().length >= n", len(CHART_TITLES), timeout=20.0)
    before = ui.wait_js(f"(H) => {{ const s = ({DELTA_STATS})(H, null); return s && s.len > 20 && s; }}")
    assert before["max"] > 0
    ui.set_number("k_d disturbance", 3)
    snap = ui.wait_snapshot(
        lambda s: s.settings.config.plant.disturbance_scale == 3.0, timeout=5.0, what="k_d = 3 applied"
    )
    assert ui.number_value("k_d disturbance") == "3"
    since = snap.t
    # The disturbance enters δ directly: the plotted |δ| after the change exceeds the last 5 s's.
    after = ui.wait_js(
        f"(H, a) => {{ const s = ({DELTA_STATS})(H, a.since);"
        " return s?.n > 0 && s.max > 1.4 * a.max && s; }",
        {"since": since, "max": before["max"]},
        timeout=12.0,
    )
    assert after["xmax"] != before["xmax"]
    assert after["createCount"] == before["createCount"]  # data pushed into the same chart

    ui.select_tab("Lessons")
    ui.click_button("Reset to defaults")
    ui.wait_snapshot(lambda s: s.settings.config.plant.disturbance_scale == 1.0, 5.0, "k_d back to 1")
    ui.select_tab("Plant")
    ui.wait_js("(H) => H.numberInput('k_d disturbance')?.value === '1'", timeout=5.0)
    ui.select_tab("Controller")


def test_pause_step_reset_play(restore):
    """Pause freezes t, Reset takes it back to 0, Step advances one dt, Play runs again."""
    ui = restore
    ui.click_button("Pause")
    snap = ui.wait_snapshot(lambda s: s.status == "paused", 5.0, "paused")
    assert not snap.playing
    time.sleep(0.5)
    assert ui.dash.live.snapshot().t == snap.t
    ui.wait_js("(H) => H.status()?.startsWith('paused')", timeout=5.0)
    assert snap.t > 0.1  # so that Reset has something to undo

    ui.click_button("Reset")
    snap = ui.wait_snapshot(lambda s: s.t < 1e-9, 5.0, "t back to 0")
    assert snap.status == "paused"
    ui.click_button("Step")
    dt = snap.settings.config.dt
    ui.wait_snapshot(lambda s: s.t == pytest.approx(dt, abs=1e-12), 5.0, "one step")

    ui.click_button("Play")
    snap = ui.wait_snapshot(lambda s: s.status == "running", 5.0, "running")
    ui.wait_snapshot(lambda s: s.t > snap.t + 0.3, 5.0, "t advancing")
    ui.wait_js("(H) => H.status()?.startsWith('running')", timeout=5.0)


def test_download_csv(ui):
    """Download CSV saves the run's log with the columns of `smc-sim run`."""
    with ui.page.expect_download(timeout=20_000) as info:
        ui.click_button("Download CSV")
    download = info.value
    assert download.suggested_filename.endswith(".csv")
    text = Path(download.path()).read_text()
    assert text.startswith("t,q1,q2,q3,q_des1"), text[:80]
    assert len(text.splitlines()) > 100


def test_divergence_is_reported_and_reset_recovers(restore):
    """π₁ = 100 at dt = 5 ms diverges: the page says so, the server survives, and Reset recovers."""
    ui = restore
    ui.select_option("dt (control period)", "5 ms")
    ui.wait_snapshot(lambda s: s.settings.config.dt == 0.005 and s.status == "running", 15.0, "dt = 5 ms")
    ui.select_tab("Observer")
    ui.set_number_until(
        "π₁ observer", 100, lambda s: s.settings.config.observer.pi1 == 100.0 or s.status == "diverged"
    )
    snap = ui.wait_snapshot(lambda s: s.status == "diverged", 15.0, "divergence")
    assert "diverged" in snap.message
    ui.wait_js("(H) => H.status()?.startsWith('diverged')", timeout=10.0)
    notice = ui.wait_js(
        "(H) => H.notifications().find((n) => n.includes('Simulation diverged'))", timeout=10.0
    )
    assert "USOSMO-SMC diverged" in notice and "usosmo" not in notice
    assert re.search(r"\d\. Both controllers are paused: press Reset\.$", notice)  # one sentence each
    assert ui.dash.live.alive

    # A divergence stays until Reset, even once the gain is sane again.
    ui.set_number("π₁ observer", 10)
    ui.wait_snapshot(lambda s: s.settings.config.observer.pi1 == 10.0, 5.0, "π₁ = 10 applied")
    time.sleep(0.3)
    assert ui.dash.live.snapshot().status == "diverged"
    ui.click_button("Reset")
    snap = ui.wait_snapshot(lambda s: s.status == "running", 10.0, "running after Reset")
    ui.wait_snapshot(lambda s: s.status == "running" and s.t > snap.t + 0.3, 5.0, "t advancing")
    ui.wait_js("(H) => H.status()?.startsWith('running')", timeout=10.0)
    # Once recovered, the notice is taken down.
    ui.wait_js("(H) => !H.notifications().some((n) => n.includes('Simulation diverged'))", timeout=10.0)

    ui.select_option("dt (control period)", "1 ms")
    snap = ui.wait_snapshot(lambda s: s.settings.config.dt == 0.001 and s.status == "running", 15.0)
    ui.wait_snapshot(lambda s: s.t > snap.t + 0.3, 5.0, "t advancing at dt = 1 ms")
    assert ui.dash.live.alive
    ui.select_tab("Controller")


def _back_to_defaults(ui, restored) -> None:
    """Reset to defaults (Lessons tab), wait until `restored(snapshot)`, and show the first tabs again."""
    ui.select_tab("Lessons")
    ui.click_button("Reset to defaults")
    ui.wait_snapshot(restored, 5.0, "defaults back")
    ui.select_tab("Controller")
    ui.select_tab("Live plots")


def test_landscape_runs_in_the_background_and_loads_a_point(restore):
    """A 2 x 2 landscape runs while the live run goes on, shows its map, and loads a point's gains."""
    ui = restore
    ui.select_tab("Landscape")
    land = ui.dash.view.landscape
    # (again if a keystroke was lost: a software-rendered page under load drops some)
    ui.set_number_until("x points", 2, lambda _: int(land.x_n.value) == 2)
    ui.set_number_until("y points", 2, lambda _: int(land.y_n.value) == 2)
    ui.set_number_until("Run length [s]", 2.5, lambda _: float(land.duration.value) == 2.5)
    t0 = ui.dash.live.snapshot().t
    ui.click_button("Run landscape")
    ui.wait_js("(H) => document.body.textContent.includes('4 variants, 0 diverged')", timeout=90.0)
    assert ui.dash.live.snapshot().t != t0 and ui.dash.live.snapshot().status == "running"
    ui.wait_js("() => [...document.querySelectorAll('img')].some((i) => i.naturalWidth > 300)", timeout=10.0)
    best = land._points[land.point.value]
    ui.click_button("Load point into the live run")
    snap = ui.wait_snapshot(
        lambda s: (
            (s.settings.config.observer.pi1, s.settings.config.observer.pi2) == (best["pi1"], best["pi2"])
        ),
        5.0,
        "the point's gains in the live run",
    )
    assert snap.status == "running"
    _back_to_defaults(ui, lambda s: s.settings.config.observer.pi1 == 10.0)


def test_the_tune_tab_shows_the_fronts_and_loads_a_point(restore):
    """A search of 100 candidates runs while the live run goes on, shows the fronts and its
    findings in words, and loads a front point's beta, Gamma and rho into the live run."""
    ui = restore
    ui.select_tab("Tune")
    tune = ui.dash.view.tune
    # (again if a keystroke was lost: a software-rendered page under load drops some)
    ui.set_number_until("Candidates", 100, lambda _: int(tune.budget.value) == 100)
    ui.set_number_until("Run length [s]", 2.5, lambda _: float(tune.duration.value) == 2.5)
    t0 = ui.dash.live.snapshot().t
    ui.click_button("Run search")
    ui.wait_js(
        "(H) => document.body.textContent.includes('points on the front from 50 trials')", timeout=120.0
    )
    assert ui.dash.live.snapshot().t != t0 and ui.dash.live.snapshot().status == "running"
    ui.wait_js("() => [...document.querySelectorAll('img')].some((i) => i.naturalWidth > 300)", timeout=10.0)
    assert ui.js('(H) => document.body.textContent.includes("front dominates")')
    point = tune._points[tune.point.value]
    assert set(point) == {"beta", "gamma", "rho"}
    assert " rad, " in tune.point.value and " N m/s ← β " in tune.point.value  # (each score in its unit)
    ui.click_button("Load front point into the live run")
    snap = ui.wait_snapshot(
        lambda s: (
            (s.settings.config.smc.beta, s.settings.config.smc.gamma, s.settings.config.smc.rho)
            == (point["beta"], point["gamma"], point["rho"])
        ),
        5.0,
        "the point's gains in the live run",
    )
    assert snap.status == "running"
    _back_to_defaults(ui, lambda s: s.settings.config.smc.beta == 10.0)


def test_switching_robots_rebuilds_the_scene_and_the_plots(restore):
    """Choosing the UR5 loads its meshes and six joints: more triangles, plots with 2 series per joint."""
    ui = restore
    triangles = ui.js("() => window.__viserTestpoints.rendererInfo.render.triangles")
    ui.select_option("Robot", "ur5")
    snap = ui.wait_snapshot(lambda s: len(s.joint_names) == 6 and s.status == "running", 60.0, "UR5 running")
    assert snap.joint_names[0] == "shoulder_pan_joint"
    ui.wait_js("(H) => H.notifications().some((n) => n.includes('now this arm'))", timeout=10.0)
    ui.wait_js(
        "(H, n) => window.__viserTestpoints.rendererInfo.render.triangles > n", triangles * 3, timeout=60.0
    )
    series = ui.wait_js(
        "(H, title) => { const e = H.chart(title); const n = e && H.lines(e).length; return n === 12 && n; }",
        DELTA_TITLE,
        timeout=30.0,
    )
    assert series == 12  # delta and delta_hat for each of the 6 joints (each with its band)
    assert ui.dash.view.options.joint.options[-1] == "6 wrist_3_joint"
    ui.select_option("Robot", "arm3")
    ui.wait_snapshot(lambda s: len(s.joint_names) == 3 and s.status == "running", 60.0, "back to arm3")
    ui.wait_js(
        "(H, title) => { const e = H.chart(title); return e && H.lines(e).length === 6; }",
        DELTA_TITLE,
        30.0,
    )
    # No update reached a control or chart of the old arm after it was taken down.
    assert not [m for m in ui.console_errors if "non-existent" in m], ui.console_errors


def test_keyboard_shortcuts_pause_step_and_reset(restore):
    """Space pauses and plays, N steps one dt without moving the camera (S would dolly it), R resets
    to t = 0, with the focus on the page (not in a text box)."""
    ui = restore
    ui.js("() => { document.activeElement?.blur(); document.body.focus(); }")
    ui.page.keyboard.press("Space")
    snap = ui.wait_snapshot(lambda s: s.status == "paused", 5.0, "paused by Space")
    time.sleep(0.3)
    snap = ui.dash.live.snapshot()
    client = next(iter(ui.dash.server.get_clients().values()))
    camera = tuple(client.camera.position)
    ui.page.keyboard.press("n")
    stepped = ui.wait_snapshot(lambda s: abs(s.t - snap.t - 1e-3) < 1e-9, 5.0, "one step by N")
    time.sleep(0.5)  # a camera move would have been reported by now
    assert tuple(client.camera.position) == camera
    ui.wait_js("(H, t) => H.status()?.includes(t)", f"t = {stepped.t:.3f} s", 5.0)  # to the ms, paused
    ui.select_option("Step by", "10 ms")
    ui.js("() => { document.activeElement?.blur(); document.body.focus(); }")
    ui.page.keyboard.press("n")
    ui.wait_snapshot(lambda s: abs(s.t - stepped.t - 0.01) < 1e-9, 5.0, "ten steps by N")
    time.sleep(0.2)
    ui.page.keyboard.press("r")
    ui.wait_snapshot(lambda s: s.t < 1e-9, 5.0, "reset by R")
    assert snap.t > 0
    ui.page.keyboard.press("Space")
    ui.wait_snapshot(lambda s: s.status == "running" and s.t > 0.2, 5.0, "running again")


def test_joint_task_runs_without_ik(restore):
    """Choosing joint sinusoids restarts the run on a joint-space task and keeps it running."""
    ui = restore
    ui.select_option("Task", "Joint sinusoids (no IK)")
    ui.wait_snapshot(
        lambda s: (
            type(s.settings.config.task).__name__ == "JointTask" and s.status == "running" and s.t > 0.3
        ),
        15.0,
        "joint task running",
    )
    ui.select_option("Task", "Cartesian path (IK)")
    ui.wait_snapshot(lambda s: type(s.settings.config.task).__name__ == "CartesianTask", 15.0, "path again")


def test_a_number_past_the_slider_range_leaves_the_box_showing_the_value_in_force(restore):
    """Typing 1000 into β's box (max 50): the run's β stays in [0.5, 50] (the widget or the guard
    clamps, whichever the keystrokes' timing reaches first) and the box shows the β in force."""
    ui = restore
    ui.set_number("β slope", 1000)
    time.sleep(0.5)

    def settled():
        beta = ui.dash.live.snapshot().settings.config.smc.beta
        shown = ui.number_value("β slope")
        return shown is not None and float(shown) == beta and 0.5 <= beta <= 50.0

    deadline = time.monotonic() + 10.0
    while not settled() and time.monotonic() < deadline:
        time.sleep(0.1)
    assert settled(), (ui.number_value("β slope"), ui.dash.live.snapshot().settings.config.smc.beta)


def test_every_slider_box_shows_its_whole_value(restore):
    """viser's number box beside a slider holds five characters: the letter's α = 2√30 (10.9544512)
    and every other box on screen, the timeline's included, show their whole value."""
    ui = restore
    ui.select_tab("Observer")
    cut = """(H) => {
      const boxes = ".mantine-Slider-root + .mantine-NumberInput-root input";
      const shown = Array.from(document.querySelectorAll(boxes))
        .filter((i) => i.getClientRects().length > 0 && i.clientWidth > 0);
      if (H.numberInput("α observer")?.value !== "10.9544512" || shown.length < 4) return null;
      return shown.filter((i) => i.scrollWidth > i.clientWidth).map((i) => i.value);
    }"""
    try:  # (the page script widens the boxes 4 times a second: a box may be cut for a moment)
        ui.wait_js(f"(H) => {{ const c = ({cut})(H); return c !== null && c.length === 0; }}", timeout=10.0)
    except AssertionError:
        raise AssertionError(f"boxes that cut their value: {ui.js(cut)}") from None


def test_a_page_from_another_origin_cannot_open_the_websocket(ui, tmp_path):
    """A web page served from elsewhere (here another port of this machine) gets its socket closed
    with 1008 before any message; the dashboard's own page is unaffected."""
    import http.server
    import threading

    port = ui.dash.server.get_port()
    (tmp_path / "evil.html").write_text(
        "<script>window.result = new Promise((done) => {"
        f"const ws = new WebSocket('ws://127.0.0.1:{port}', ['viser-v' + {json.dumps(_viser_version())}]);"
        "let got = 0; ws.onmessage = () => got++;"
        "ws.onclose = (e) => done({code: e.code, got}); setTimeout(() => done({code: -1, got}), 8000);"
        "});</script>"
    )
    handler = lambda *a: http.server.SimpleHTTPRequestHandler(*a, directory=str(tmp_path))  # noqa: E731
    evil = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=evil.serve_forever, daemon=True).start()
    page = ui.page.context.new_page()
    try:
        page.goto(f"http://127.0.0.1:{evil.server_address[1]}/evil.html")
        result = page.evaluate("window.result")
    finally:
        page.close()
        evil.shutdown()
    assert result == {"code": 1008, "got": 0}, result
    assert ui.dash.live.snapshot().status in ("running", "paused")


def _viser_version() -> str:
    import viser

    return viser.__version__


def test_the_torque_plot_draws_the_smc_switching_as_a_band_of_each_buckets_extremes(restore):
    """At the 5 s window, paused after 3 s: each SMC torque is a band (uPlot's band fill between two
    series) whose edges at every bucket equal the log's min and max over that bucket's control steps,
    and the line on it (the bucket's mean) lies inside the band; never one polyline through min and
    max. The band is wide (the SMC switches every step) and the lines come after every band."""
    from smc_core.live import Pause

    ui = restore
    ui.wait_snapshot(lambda s: s.status == "running" and s.t > 3.0, timeout=30.0, what="3 s of run")
    ui.dash.live.submit(Pause())
    snap = ui.wait_snapshot(lambda s: s.status == "paused", timeout=10.0, what="paused")
    chart = ui.wait_js(
        """(H, t) => {
          const e = H.chart("Torques"); if (!e) return null;
          const u = e.chart, x = u.data[0];
          if (!u.bands || !u.bands.length || Math.abs(x[x.length - 1] - t) > 0.0015) return null;
          const arr = (a) => Array.from(a);
          return {x: arr(x), bands: u.bands.map((b) => [arr(u.data[b.series[0]]), arr(u.data[b.series[1]])]),
                  lines: u.series.map((s, i) => [s.label, i]).filter(([l]) => l !== "band" && l !== "t [s]")
                           .map(([l, i]) => [l, arr(u.data[i])]),
                  firstLine: u.series.findIndex((s, i) => i > 0 && s.label !== "band"),
                  lastBand: Math.max(...u.bands.map((b) => Math.max(...b.series)))};
        }""",
        snap.t,
        timeout=15.0,
    )
    log = next(r for r in ui.dash.live.export_logs() if r.controller == "smc")
    t, tau = log.array("t"), log.array("tau")
    x = np.array(chart["x"])
    n = tau.shape[1]
    assert chart["firstLine"] > chart["lastBand"]  # every line is drawn over every band
    widths = []
    for j in range(n):  # the SMC's bands come first: its joints in order
        hi, lo = (np.array(v) for v in chart["bands"][j])
        mean = np.array(chart["lines"][j][1])
        for k in range(1, len(x)):
            rows = (t > x[k - 1] + 1e-9) & (t <= x[k] + 1e-9)
            assert rows.sum() > 1
            assert lo[k] == np.float32(tau[rows, j].min()) and hi[k] == np.float32(tau[rows, j].max())
        assert np.all(lo <= mean + 1e-3) and np.all(mean <= hi + 1e-3)
        widths.append(float(np.median(hi - lo)))
    assert min(widths) > 10.0, widths  # a band tens of N m wide, not a line


def test_the_log_charts_legends_show_values_in_their_units(restore):
    """Hovering the tracking-error chart of joint 3, its legend reads each controller's |e₃| as
    m.m·10ⁿ rad, the value the chart plots as log₁₀ (never the exponent -3.67 as if it were the
    error), with its bucket's band ends where it has one, also when the chart's series were made
    anew under a cursor that has not moved since; the torque chart's legend reads in N m with a
    true minus sign (V10: "-97.176")."""
    from smc_core.live import Pause

    ui = restore
    joint = ui.dash.view.options.joint
    joint.value = joint.options[3]  # one joint: the legend has room for values
    ui.wait_snapshot(lambda s: s.status == "running" and s.t > 1.5, timeout=30.0, what="1.5 s of run")
    ui.dash.live.submit(Pause())
    ui.wait_snapshot(lambda s: s.status == "paused", timeout=10.0, what="paused")
    read = """(H) => {
          const e = H.chart("Tracking error"); if (!e) return null;
          const u = e.chart, i = Math.floor(u.data[0].length / 2);
          u.setCursor({left: u.valToPos(u.data[0][i], "x"), top: 10});
          const rows = Array.from(u.root.querySelectorAll(".u-legend .u-series"))
            .filter((r) => r.style.display !== "none"
                           && r.querySelector(".u-label")?.textContent !== "t [s]");
          const values = rows.map((r) => r.querySelector(".u-value")?.textContent || "");
          const plotted = u.series.map((s, k) => [s.label, k]).filter(([l]) => l !== "band" && l !== "t [s]")
            .map(([_, k]) => u.data[k][u.cursor.idx]);
          const formatted = u.series.map((s) => !!(s.value && s.value.smcLab));
          return {values, plotted, idx: u.cursor.idx, formatted};
        }"""
    deadline = time.monotonic() + scaled(15.0)
    shown = None
    while time.monotonic() < deadline:
        shown = ui.js(read)
        # (a chart just rebuilt for joint 3 is formatted by the page script within its 250 ms look)
        if (
            shown
            and shown["idx"] is not None
            and shown["values"]
            and all(v.endswith(" rad") for v in shown["values"])
        ):
            break
        time.sleep(0.2)
    assert shown and all(v.endswith(" rad") for v in shown["values"]), shown
    assert shown["values"] and len(shown["values"]) == len(shown["plotted"])
    superscript = str.maketrans("⁻⁰¹²³⁴⁵⁶⁷⁸⁹", "-0123456789")
    for text, plotted in zip(shown["values"], shown["plotted"]):
        match = re.fullmatch(r"(\d\.\d)·10([⁻⁰¹²³⁴⁵⁶⁷⁸⁹]+)(?: \([^…]+…[^…]+\))? rad", text)
        assert match, text
        value = float(match[1]) * 10.0 ** int(match[2].translate(superscript))
        assert value == pytest.approx(10.0**plotted, rel=0.06), (text, plotted)
    # Series made anew (as uplot-react does when a chart is rebuilt) come with uPlot's own number
    # format, and the legend is written with it at once; the cursor then stays where it is, as a
    # student's mouse may. The page script's next look formats them and rewrites the legend.
    ui.js(
        """(H) => { const u = H.chart("Tracking error").chart;
             u.series.forEach((s) => {
               if (s.smcLog10) s.value = (u, v) => v == null ? "--" : v.toFixed(3);
             });
             u.setLegend({idx: u.cursor.idx}); }"""
    )
    legend = """(H) => Array.from(
            H.chart("Tracking error").chart.root.querySelectorAll(".u-legend .u-series"))
          .filter((r) => r.style.display !== "none"
                         && r.querySelector(".u-label")?.textContent !== "t [s]")
          .map((r) => r.querySelector(".u-value")?.textContent || "")"""
    again = ui.wait_js(
        f"(H) => {{ const v = ({legend})(H); return v.every((x) => x.endsWith(' rad')) && v; }}"
    )
    assert again == shown["values"], (again, shown["values"])
    torques = ui.wait_js(
        """(H) => { const c = H.chart("Torques"); if (!c) return null; const u = c.chart;
             u.setCursor({left: u.valToPos(u.data[0][Math.floor(u.data[0].length / 2)], "x"), top: 10});
             const v = Array.from(u.root.querySelectorAll(".u-legend .u-series"))
               .filter((r) => r.style.display !== "none"
                              && r.querySelector(".u-label")?.textContent !== "t [s]")
               .map((r) => r.querySelector(".u-value")?.textContent || "");
             return v.length && v.every((x) => x.endsWith(" N m")) && v; }"""
    )
    number = r"−?[\d.]+(?:·10[⁻⁰¹²³⁴⁵⁶⁷⁸⁹]+)?"
    for text in torques:
        assert re.fullmatch(rf"{number}(?: \({number}…{number}\))? N m", text) and "-" not in text, text


def test_the_phase_plane_has_ticks_the_first_time_its_tab_opens(restore):
    """The phase plane is built while its tab is hidden; when the tab is first opened, both its axes
    carry tick labels (uPlot computed them at size 0 and showed none until a resize)."""
    ui = restore
    ui.wait_snapshot(lambda s: s.t > 0.5, timeout=30.0, what="the run going")
    ui.select_tab("Phase plane")
    try:
        labels = ui.wait_js(
            """(H) => { const e = H.chart("Phase plane"); if (!e || !e.chart.root.offsetWidth) return null;
                 const v = e.chart.axes.map((a) => (a._values || []).filter((x) => x !== "" && x != null));
                 return v.length >= 2 && v[0].length >= 3 && v[1].length >= 3 ? v : null; }""",
            timeout=15.0,
        )
    finally:
        ui.select_tab("Live plots")
    assert all(len(axis) >= 3 for axis in labels)


def test_the_page_says_which_tab_it_shows_and_the_hidden_charts_are_not_sent(restore):
    """The page script reports the plot panel's open tab: at rest the Live plots, and the phase
    plane gets no data meanwhile; with the Phase plane open, the phase plane is drawn and the time
    charts get none; back on the Live plots, they are drawn again."""
    ui = restore
    view = ui.dash.view
    (client_id,) = ui.dash.server.get_clients()
    tabs = view.shown_tabs

    def unchanged(handle, seconds: float = 1.0) -> bool:
        before, end = handle._impl.props.data, time.monotonic() + seconds
        while time.monotonic() < end:
            if handle._impl.props.data is not before:
                return False
            time.sleep(0.05)
        return True

    wait_for(lambda: tabs.page(client_id) == {"Live plots"}, 10.0, "the Live plots reported")
    assert unchanged(view.phase.handle) and not unchanged(view.plots.handles["delta"])
    ui.select_tab("Phase plane")
    try:
        wait_for(lambda: tabs.page(client_id) == {"Phase plane"}, 10.0, "the Phase plane reported")
        time.sleep(0.3)
        assert unchanged(view.plots.handles["delta"]) and not unchanged(view.phase.handle)
    finally:
        ui.select_tab("Live plots")
    wait_for(lambda: tabs.page(client_id) == {"Live plots"}, 10.0, "back on the Live plots")
    assert not unchanged(view.plots.handles["delta"])


def test_every_time_chart_labels_at_least_three_y_ticks(ui):
    """Each time chart's y axis, as uPlot drew it, carries three or more labelled ticks (a short
    torque chart had two: "0, −200")."""
    counts = ui.wait_js(
        """(H) => { const c = H.timeCharts().filter((e) => e.chart.root.offsetWidth > 0);
             if (c.length < 4) return null;
             const n = c.map((e) => (e.chart.axes[1]._values || [])
               .filter((v) => v !== "" && v != null).length);
             return n.every((k) => k > 0) && n; }""",
        timeout=20.0,
    )
    assert min(counts) >= 3, counts


def test_the_plots_share_one_cursor(ui):
    """Every chart's uPlot cursor is synced under one key, so hovering one shows the instant in all."""
    keys = ui.wait_js(
        "(H) => { const c = H.timeCharts(); return c.length >= 3 && c.map((e) => e.chart.cursor.sync?.key) }",
        timeout=20.0,
    )
    assert len(set(keys)) == 1 and keys[0]


@pytest.mark.parametrize(
    ("title", "ticks"),
    [("Tracking error", ["10⁻⁹", "10⁻⁶", "10⁻³", "1"]), ("Observer error", ["10⁻⁶", "10⁻³", "1", "10³"])],
)
def test_the_log_axes_name_their_decades(ui, title, ticks):
    """The error charts' y ticks, as uPlot drew them, are powers of ten (uPlot's own log axis had
    printed 1e-6 and 1e-4 both as "0"); the data are log10 values inside the axis."""
    got = ui.wait_js(
        """(H, title) => {
          const e = H.chart(title);
          if (!e || e.chart.data[0].length < 10 || !e.chart.axes[1]._values) return null;
          let lo = Infinity, hi = -Infinity;
          for (const s of e.chart.data.slice(1)) {
            for (const v of s) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
          }
          const y = e.chart.scales.y;
          return {ticks: e.chart.axes[1]._values, lo, hi, min: y.min, max: y.max};
        }""",
        title,
        timeout=20.0,
    )
    assert got["ticks"] == ticks, got
    assert got["min"] <= got["lo"] and got["hi"] <= got["max"], got


def test_one_joint_held_scales_and_presenter_view(restore):
    """Choosing joint 2 leaves one series per controller, with values at the cursor; holding the
    scales freezes the torque axis while its data move; presenter view enlarges the type (≥ 18 px)
    and the plot panel, and shows the torques and tracking errors."""
    ui = restore
    ui.dash.view.options.joint.value = "2 joint2"
    labels = ui.wait_js(
        """(H) => { const e = H.chart("Torques"); const l = e && H.lines(e).map((s) => s.label);
                    return l && l.length === 2 && l; }""",
        timeout=20.0,
    )
    assert labels == ["SMC τ₂", "USOSMO τ₂"]
    ui.wait_js(X_FOLLOWS, timeout=20.0)  # the rebuilt charts' x axes follow the data
    assert ui.js(
        "(H) => H.chart('Torques').chart.root.querySelector('.u-legend').classList.contains('u-live')"
    )
    ui.dash.view.options.hold.value = True
    wait_for(lambda: ui.dash.view.plots._held is not None, 10.0)
    held = list(ui.dash.view.plots._held[1])  # the torque range when Hold was set
    ui.wait_js(
        "(H, r) => { const s = H.chart('Torques').chart.scales.y; return s.min === r[0] && s.max === r[1]; }",
        held,
        timeout=20.0,
    )
    first = ui.js("(H) => H.chart('Torques').chart.data[0][0]")
    ui.wait_js("(H, x) => H.chart('Torques').chart.data[0][0] > x + 0.3", first, timeout=10.0)
    assert ui.js("(H) => { const s = H.chart('Torques').chart.scales.y; return [s.min, s.max]; }") == held
    width = ui.js("(H) => H.chart('Torques').chart.root.getBoundingClientRect().width")
    # The type as the page renders it: titles and legends (DOM) and ticks (canvas, uPlot's font).
    sizes = ui.js(
        """(H) => H.charts().filter((e) => e.chart.root.getClientRects().length).map((e) => [
          parseFloat(getComputedStyle(e.chart.root.querySelector('.u-title')).fontSize),
          parseFloat(getComputedStyle(e.chart.root.querySelector('.u-legend')).fontSize),
          parseFloat(e.chart.axes[1].font[0])])"""
    )
    assert len(sizes) == 4 and min(min(x) for x in sizes) >= 14, sizes
    ui.dash.view.presenter.value = True
    size = ui.wait_js(
        """(H, w) => {
          const e = H.chart('Torques');
          if (!e || e.chart.root.getBoundingClientRect().width <= w + 50) return null;
          return parseFloat(getComputedStyle(e.chart.root.querySelector('.u-title')).fontSize);
        }""",
        width,
        timeout=20.0,
    )
    assert size >= 18
    # Presenter view shows the two charts of the comparison, torques and tracking errors.
    titles = ui.wait_js(
        """(H) => { const t = H.charts().filter((e) => e.chart.root.getClientRects().length)
             .map((e) => e.chart.root.querySelector('.u-title').textContent);
             return t.length === 2 && t; }""",
        timeout=20.0,
    )
    assert titles[0].startswith("Torques") and titles[1].startswith("Tracking error"), titles
    ui.wait_js(X_FOLLOWS, 2, timeout=20.0)
    ui.dash.view.controls.window.value = "1 s"
    one_second = "(H) => { const x = H.chart('Torques')?.chart.data[0]; return x && x.at(-1) - x[0] < 1.1; }"
    ui.wait_js(one_second)
    ui.wait_js(X_FOLLOWS, 2, timeout=20.0)


@pytest.mark.parametrize(("width", "height", "plots"), [(1280, 720, 3), (1600, 1000, 4), (1000, 700, 2)])
def test_the_plots_and_the_arms_share_the_screen(ui, width, height, plots):
    """At 1280x720 CSS px (a 1080p projector at 150 %) three plots, at 1600x1000 four, lie wholly
    inside the viewport; at every size the camera is framed for the 3-D canvas the panels leave
    (tests/test_plot_layout.py shows that such a camera sees both arms whole)."""
    from geometry import project

    from app.scene.arms import arm_layout

    page = ui.page.context.new_page()
    try:
        page.set_viewport_size({"width": width, "height": height})
        before = set(ui.dash.server.get_clients())
        page.goto(ui.dash.url)
        page.evaluate(ui.helpers)
        boxes = page.wait_for_function(
            """(n) => {
              const c = window.__smcTest.timeCharts();
              if (c.length < 4) return null;
              const r = c.map((e) => e.chart.root.querySelector("canvas").getBoundingClientRect());
              if (r.some((b) => b.width < 100)) return null;  // not laid out yet
              return r.map((b) => [b.left, b.top, b.right, b.bottom]);
            }""",
            arg=plots,
            timeout=30_000,
            polling=200,
        ).json_value()
        inside = [b for b in boxes if b[0] >= 0 and b[1] >= 0 and b[2] <= width and b[3] <= height]
        assert len(inside) >= plots, (boxes, width, height)
        canvas = page.evaluate(
            """() => { const r = [...document.querySelectorAll('canvas')].filter((c) => !c.closest('.uplot'))
                         .map((c) => c.getBoundingClientRect()).sort((a, b) => b.width - a.width)[0];
                       return [r.width, r.height]; }"""
        )
        client = next(c for i, c in ui.dash.server.get_clients().items() if i not in before)
        config = ui.dash.view.controls.applied.config
        path = config.task.position(config.times()[::50])
        _, spacing, height = arm_layout(path)
        points = [(0.0, y, z) for y in (0.0, -spacing) for z in (0.0, height)]  # bases and titles
        points += [p + np.array([0.0, y, 0.0]) for p in path[::25] for y in (0.0, -spacing)]

        def seen() -> bool:  # with the camera this page reports, for its canvas
            cam = client.camera
            aspect = canvas[0] / canvas[1]
            ndc = [project(p, cam.position, cam.look_at, aspect, cam.fov) for p in points]
            return all(abs(x) < 1 and abs(y) < 1 for x, y in ndc)

        assert wait_for(seen, 10.0, "both arms inside this page's 3-D canvas")
    finally:
        page.close()


def test_the_page_sends_nothing_the_guard_refuses(ui):
    """Every message the real page sent in this module (every control, keys, tabs) passed the guard.

    Last in the module on purpose: it reads the count the tests above left."""
    assert ui.dash.guard.refused == 0
