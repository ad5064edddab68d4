"""One dashboard and one headless Chromium page for the whole browser module.

Software WebGL draws a few frames per second on the test machine, so Playwright's locator actions
(which wait for stable frames) are slow: the `Ui` helper finds controls with JavaScript, focuses them
there and types with `page.keyboard`, and waits with `wait_for_function(..., polling=50)`. The browser
throttles GUI input to one message per 50 ms, so every scripted input is followed by a short pause.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from waiting import scaled

from app.server.headless import CHROMIUM, CHROMIUM_ARGS

HERE = Path(__file__).resolve().parent


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Every test in this folder starts Chromium: it carries the `browser` marker (`make test-fast`
    deselects them)."""
    for item in items:
        if HERE in Path(str(item.fspath)).resolve().parents:
            item.add_marker(pytest.mark.browser)


INPUT_GAP = 0.12
"""Pause after each scripted GUI input [s]: more than the client's 50 ms send throttle."""

# JavaScript helpers, installed once in the page (they only read the DOM and dispatch input).
JS_HELPERS = r"""
() => {
  const labels = () => Array.from(document.querySelectorAll("label[for]"));
  const H = {
    labels: () => labels().map((l) => l.textContent),
    visibleLabels: () => labels().filter((l) => l.getClientRects().length > 0).map((l) => l.textContent),
    // The visible one first: two tabs may each have a "Run length [s]" (a visited tab stays mounted).
    label: (text) => {
      const all = labels().filter((l) => l.textContent === text);
      return all.find((l) => l.getClientRects().length > 0) || all[0] || null;
    },
    // The row of a labelled control: the closest ancestor of the label holding the control itself.
    row: (text) => {
      const l = H.label(text);
      if (!l) return null;
      const control = document.getElementById(l.htmlFor);
      if (!control) return null;
      let row = l.parentElement;
      while (row && !row.contains(control)) row = row.parentElement;
      return row;
    },
    numberInput: (text) => H.row(text)?.querySelector("input:not([type=hidden])") || null,
    status: () => {
      const p = Array.from(document.querySelectorAll("p")).find(
        (e) => e.querySelector("strong") && e.textContent.includes(" · t = "));
      return p ? p.textContent : null;
    },
    tabs: () => Array.from(document.querySelectorAll("[role=tab][data-dock-tab]")),
    buttons: (text) => Array.from(document.querySelectorAll("button")).filter(
      (b) => b.textContent.trim() === text),
    notifications: () => Array.from(document.querySelectorAll(".mantine-Notification-root")).map(
      (n) => n.textContent),
    charts: () => Object.values(window.__viserTestpoints?.uplots || {}).filter((e) => e && e.chart),
    // The time charts of the Live plots tab (not the phase plane, whose x is e).
    timeCharts: () => H.charts().filter(
      (e) => !(e.chart.root.querySelector(".u-title")?.textContent || "").startsWith("Phase plane")),
    // A chart's lines: its series but the x axis and the bands' edges (labelled "band").
    lines: (e) => e.chart.series.slice(1).filter((s) => s.label !== "band"),
    chart: (prefix) => H.charts().find(
      (e) => (e.chart.root.querySelector(".u-title")?.textContent || "").startsWith(prefix)) || null,
  };
  window.__smcTest = H;
  return true;
}
"""


class Ui:
    """Drives the page with JavaScript focus and keyboard input; reads the LiveRun's snapshots."""

    helpers = JS_HELPERS
    """The page helpers (window.__smcTest), for a test that opens a page of its own."""

    def __init__(self, page: Any, dash: Any) -> None:
        self.page = page
        self.dash = dash
        self.page_errors: list[str] = []
        page.on("pageerror", lambda exc: self.page_errors.append(str(exc)))
        self.console_errors: list[str] = []
        """Messages the page logged as errors (viser logs a message about a removed control so)."""
        page.on("console", lambda m: self.console_errors.append(m.text) if m.type == "error" else None)

    # -- reading ----------------------------------------------------------------------------------
    def js(self, expression: str, arg: Any = None) -> Any:
        """Evaluate `(H, arg) => ...` with the helper object H."""
        return self.page.evaluate(f"(arg) => ({expression})(window.__smcTest, arg)", arg)

    def wait_js(self, expression: str, arg: Any = None, timeout: float = 10.0) -> Any:
        """Wait until `(H, arg) => ...` is truthy in the page; returns its value."""
        from playwright.sync_api import TimeoutError as PlaywrightTimeout

        timeout = scaled(timeout)
        try:
            handle = self.page.wait_for_function(
                f"(arg) => ({expression})(window.__smcTest, arg)", arg=arg, polling=50, timeout=timeout * 1e3
            )
        except PlaywrightTimeout:
            snap = self.dash.live.snapshot()
            state = self.js("(H) => [H.status(), H.notifications()]")
            raise AssertionError(
                f"page condition not met within {timeout} s: {expression} (arg {arg!r}); page status "
                f"{state[0]!r}, notifications {state[1]!r}; snapshot "
                f"{None if snap is None else (snap.status, round(snap.t, 3), snap.message)}"
            ) from None
        return handle.json_value()

    def status(self) -> str | None:
        """The status line's text as the page shows it."""
        return self.js("(H) => H.status()")

    def wait_snapshot(self, pred: Callable[[Any], bool], timeout: float = 10.0, what: str = "") -> Any:
        """Poll `dash.live.snapshot()` until `pred(snapshot)`; returns that snapshot."""
        timeout = scaled(timeout)
        deadline = time.monotonic() + timeout
        snap = None
        while time.monotonic() < deadline:
            snap = self.dash.live.snapshot()
            if snap is not None and pred(snap):
                return snap
            time.sleep(0.05)
        brief = None if snap is None else (snap.status, round(snap.t, 3), snap.message, snap.settings)
        raise AssertionError(f"timed out after {timeout} s waiting for {what or pred}; last: {brief}")

    # -- acting -----------------------------------------------------------------------------------
    def click_button(self, text: str) -> None:
        """Click the (single) GUI button with this caption."""
        n = self.js(
            "(H, t) => { const b = H.buttons(t); if (b.length === 1) b[0].click(); return b.length; }", text
        )
        assert n == 1, f"expected one button {text!r}, found {n}"
        time.sleep(INPUT_GAP)

    def select_tab(self, title: str) -> None:
        """Activate a tab of the tab group (keyboard: focus it, press Enter) and wait until it shows."""
        found = self.js(
            "(H, t) => { const e = H.tabs().find((x) => x.title === t); if (e) e.focus(); return !!e; }",
            title,
        )
        assert found, f"no tab {title!r}"
        self.page.keyboard.press("Enter")
        self.wait_js(
            "(H, t) => H.tabs().some((x) => x.title === t && x.getAttribute('aria-selected') === 'true')",
            title,
            timeout=5.0,
        )
        time.sleep(INPUT_GAP)

    def open_folder(self, title: str) -> None:
        """Expand a collapsed folder by clicking its title (no-op if it is open)."""
        opened = self.js(
            """(H, t) => {
              const title = Array.from(document.querySelectorAll("legend, button, div, span")).find(
                (e) => e.childElementCount <= 1 && e.textContent.trim() === t);
              if (!title) return false;
              const folder = title.closest("fieldset") || title.parentElement;
              const first = folder.querySelector("label[for]");
              if (!first || !first.getClientRects().length) title.click();
              return true;
            }""",
            title,
        )
        assert opened, f"no folder titled {title!r}"
        time.sleep(INPUT_GAP)

    def set_number(self, label: str, value: float | str) -> None:
        """Type a value into the number box of a slider row and press Enter."""
        found = self.js(
            "(H, t) => { const i = H.numberInput(t); if (i) { i.focus(); i.select(); } return !!i; }",
            label,
        )
        assert found, f"no number input in the row labelled {label!r}"
        self.page.keyboard.type(str(value))
        self.page.keyboard.press("Enter")
        self.js("() => document.activeElement && document.activeElement.blur()")
        time.sleep(INPUT_GAP)

    def set_number_until(self, label: str, value: float, done: Callable[[Any], bool], tries: int = 3) -> Any:
        """Type a value into a slider's box until the run's snapshot shows it applied (`done`), again
        if a keystroke was lost (a software-rendered page under load drops some); that snapshot."""
        for _ in range(tries):
            self.set_number(label, value)
            deadline = time.monotonic() + scaled(5.0)
            while time.monotonic() < deadline:
                snap = self.dash.live.snapshot()
                if snap is not None and done(snap):
                    return snap
                time.sleep(0.05)
        raise AssertionError(f"{label} = {value} never applied")

    def scrub_to(self, t: str, tries: int = 3) -> Any:
        """Type an instant into the timeline's box, again if a keystroke was lost (a software-
        rendered page under load drops some); the snapshot replaying it, or None."""
        for _ in range(tries):
            self.set_number("Timeline t [s]", t)
            deadline = time.monotonic() + scaled(5.0)
            while time.monotonic() < deadline:
                snap = self.dash.live.snapshot()
                if snap.scrubbing and abs(snap.t - float(t)) < 1e-9:
                    return snap
                time.sleep(0.05)
        return None

    def set_text(self, label: str, text: str) -> None:
        """Type text into a labelled text box (replacing what it holds) and press Enter."""
        found = self.js(
            """(H, t) => {
              // (viser's text input does not carry the id its label points to: take the row's input)
              let row = H.label(t);
              while (row && !row.querySelector("input")) row = row.parentElement;
              const i = row ? row.querySelector("input") : null;
              if (i) { i.focus(); i.select(); } return !!i;
            }""",
            label,
        )
        assert found, f"no text box labelled {label!r}"
        self.page.keyboard.type(text)
        self.page.keyboard.press("Enter")
        self.js("() => document.activeElement && document.activeElement.blur()")
        time.sleep(INPUT_GAP)

    def set_text_until(self, label: str, text: str, done: Callable[[], Any], tries: int = 3) -> Any:
        """Type text into a labelled text box until `done()` holds, again if a keystroke was lost
        (a software-rendered page under load drops some); what `done()` returned."""
        for _ in range(tries):
            self.set_text(label, text)
            deadline = time.monotonic() + scaled(5.0)
            while time.monotonic() < deadline:
                if got := done():
                    return got
                time.sleep(0.05)
        raise AssertionError(f"{label} = {text!r} never took effect")

    def number_value(self, label: str) -> str | None:
        """What a slider row's number box shows."""
        return self.js("(H, t) => H.numberInput(t)?.value ?? null", label)

    def dropdown_options(self, label: str) -> list[str]:
        """Open a dropdown, read its options, close it again."""
        self._open_dropdown(label)
        options = self.js(
            """(H, t) => {
              const i = document.getElementById(H.label(t).htmlFor);
              const box = document.getElementById(i.getAttribute("aria-controls"));
              return Array.from(box.querySelectorAll("[role=option]")).map((o) => o.textContent);
            }""",
            label,
        )
        self.page.keyboard.press("Escape")
        self.js("() => document.activeElement && document.activeElement.blur()")
        time.sleep(INPUT_GAP)
        return options

    def select_option(self, label: str, option: str) -> None:
        """Choose an option of a dropdown by its text."""
        self._open_dropdown(label)
        clicked = self.js(
            """(H, [t, o]) => {
              const i = document.getElementById(H.label(t).htmlFor);
              const box = document.getElementById(i.getAttribute("aria-controls"));
              const opt = Array.from(box.querySelectorAll("[role=option]")).find((x) => x.textContent === o);
              if (opt) opt.click();
              return !!opt;
            }""",
            [label, option],
        )
        assert clicked, f"dropdown {label!r} has no option {option!r}"
        self.wait_js(
            "(H, [t, o]) => document.getElementById(H.label(t).htmlFor).value === o", [label, option], 5.0
        )
        self.js("() => document.activeElement && document.activeElement.blur()")
        time.sleep(INPUT_GAP)

    def _open_dropdown(self, label: str) -> None:
        found = self.js(
            """(H, t) => {
              const l = H.label(t); const i = l && document.getElementById(l.htmlFor);
              if (!i) return false; i.focus(); i.click(); return true;
            }""",
            label,
        )
        assert found, f"no dropdown labelled {label!r}"
        self.wait_js(
            """(H, t) => {
              const i = document.getElementById(H.label(t).htmlFor);
              return i.getAttribute("aria-expanded") === "true" && i.getAttribute("aria-controls")
                && document.getElementById(i.getAttribute("aria-controls"));
            }""",
            label,
            timeout=5.0,
        )


def default_settings():
    """The settings a fresh dashboard runs with."""
    from smc_core import SimConfig
    from smc_core.live import LiveSettings

    return LiveSettings(config=SimConfig())


@pytest.fixture(scope="module")
def dash() -> Iterator[Any]:
    """The dashboard under test, on a free loopback port."""
    if not CHROMIUM.exists():
        pytest.skip(f"{CHROMIUM} is not installed")
    from app.dashboard import Dashboard

    d = Dashboard(port=0, verbose=False)
    try:
        yield d
    finally:
        d.close()


@pytest.fixture(scope="module")
def ui(dash) -> Iterator[Ui]:
    """One Chromium page on the dashboard, loaded until the GUI labels are there."""
    sync_api = pytest.importorskip("playwright.sync_api")
    with tempfile.TemporaryDirectory(prefix="smc-browser-") as profile, sync_api.sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            profile,
            executable_path=str(CHROMIUM),
            args=list(CHROMIUM_ARGS),
            viewport={"width": 1400, "height": 1000},
            accept_downloads=True,
        )
        try:
            page = context.pages[0] if context.pages else context.new_page()
            page.set_default_timeout(30_000)
            u = Ui(page, dash)
            page.goto(dash.url)
            page.evaluate(JS_HELPERS)
            u.wait_js("(H) => H.label('dt (control period)') && H.status()", timeout=30.0)
            yield u
        finally:
            context.close()


@pytest.fixture
def restore(ui) -> Iterator[Ui]:
    """After the test: the default settings, playing (set server-side, the page follows)."""
    yield ui
    from app.controls.choices import PRESETS
    from smc_core.live import Play, Reset

    controls = ui.dash.view.controls
    ui.dash.view.options.joint.value = "all"
    ui.dash.view.options.hold.value = False
    ui.dash.view.presenter.value = False
    controls.step_size.value = "1 control step"
    controls.dt.value = "1 ms"
    controls.load(PRESETS["Letter, Table 1"]())
    ui.dash.live.submit(Play())
    want = default_settings()
    snap = ui.wait_snapshot(lambda s: s.settings == want, timeout=15.0, what="default settings")
    if snap.status in ("diverged", "error"):  # only if the test left the run stuck
        ui.dash.live.submit(Reset())
    ui.wait_snapshot(lambda s: s.status == "running", timeout=15.0, what="running again")
    # The first tabs again, whatever the test left open (a test that failed in another tab would
    # leave the next one's charts hidden, at size 0).
    ui.select_tab("Controller")
    ui.select_tab("Live plots")
