"""Settings files and lessons in a real browser: Save and Load round-trip, a bad file is refused,
and a lesson runs its steps."""

from __future__ import annotations

import json
import time
from pathlib import Path

from waiting import wait_for

from app.lessons.tab import NAV_GAP
from smc_core.settings_file import loads


def _upload(ui, path: Path) -> None:
    """Give the Load settings button a file, as picking one in the file dialog does."""
    with ui.page.expect_file_chooser(timeout=20_000) as chooser:
        ui.click_button("Load settings")
    chooser.value.set_files(str(path))


def test_saved_settings_load_back_and_a_bad_file_is_refused(ui, tmp_path):
    """Save downloads every setting; after a change, loading that file puts every setting back;
    a file with a negative gain changes nothing and the page says why; a file over the cap is
    refused at once and the button takes the next one."""
    with ui.page.expect_download(timeout=20_000) as info:
        ui.click_button("Save settings")
    saved_path = Path(info.value.path())
    saved = loads(saved_path.read_bytes())
    assert saved.config == ui.dash.view.controls.applied.config

    ui.set_number("ρ switching", "3")
    ui.wait_snapshot(lambda s: s.settings.config.smc.rho == 3.0, what="ρ = 3 applied")
    _upload(ui, saved_path)
    ui.wait_snapshot(lambda s: s.settings.config == saved.config, timeout=20.0, what="the file's settings")
    ui.wait_js("(H) => H.notifications().some((n) => n.includes('Settings loaded'))", timeout=10.0)

    data = json.loads(saved_path.read_text())
    data["config"]["smc"]["beta"] = -2.0
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    before = ui.dash.view.controls.applied
    _upload(ui, bad)
    text = ui.wait_js("(H) => H.notifications().find((n) => n.includes('Settings not loaded'))", timeout=20.0)
    assert "SmcGains.beta must be > 0" in text
    wait_for(lambda: ui.dash.view.controls.applied == before, 2.0, "nothing applied")
    assert ui.dash.guard.refused == 0

    # A file over the button's cap is refused at its start: the page's "Uploading" toast goes with
    # it (viser's page would wait for the bytes forever, its button disabled), and the button
    # takes the next file.
    big = tmp_path / "big.json"
    big.write_bytes(b" " * (ui.dash.guard.limits.upload_cap + 1))
    _upload(ui, big)
    ui.wait_js("(H) => H.notifications().some((n) => n.includes('takes files of up to'))", timeout=20.0)
    ui.wait_js("(H) => !H.notifications().some((n) => n.includes('Uploading'))", timeout=10.0)
    assert not any("uploaded successfully" in n for n in ui.js("(H) => H.notifications()"))
    ui.set_number("ρ switching", "3")
    ui.wait_snapshot(lambda s: s.settings.config.smc.rho == 3.0, what="ρ = 3 applied again")
    _upload(ui, saved_path)
    ui.wait_snapshot(lambda s: s.settings.config == saved.config, timeout=20.0, what="loaded after a refusal")


def test_a_lesson_runs_its_steps_as_written(ui):
    """Lesson 1 from the Lessons tab: Start runs the SMC alone and pauses at 3 s, then its text
    quotes the run's switching rate and ticks its claims; Next opens the Phase plane tab on the
    page; Next again sets δ = 4, pauses at 6 s and goes back to the Live plots; the tab says which
    step it is on."""
    ui.select_tab("Lessons")
    assert ui.js("(H) => document.getElementById(H.label('Lesson').htmlFor).value").startswith("1. ")
    ui.click_button("Start")
    ui.wait_snapshot(
        lambda s: s.settings.mode == "smc" and s.status == "paused" and abs(s.t_end - 3.0) < 1e-9,
        timeout=30.0,
        what="step 1: the SMC alone, paused at 3 s",
    )
    rate = ui.wait_js(
        "(H) => { const m = document.body.innerText.match(/changed sign (\\d+) times a second/);"
        " return m && document.body.innerText.includes('✓') && m[1]; }",
        timeout=20.0,
    )
    snap = ui.dash.live.snapshot()
    assert int(rate) == round(max(snap.runs[0].metrics["switch_rate"]))  # the readout's value, filled in
    active = "(H, t) => H.tabs().some((e) => e.title === t && e.getAttribute('aria-selected') === 'true')"
    ui.click_button("Next ▶")
    ui.wait_js("(H) => document.body.innerText.includes('step 2 of 4')")
    ui.wait_js(active, "Phase plane", timeout=10.0)  # the step opened it on the page
    # The step's card stands in that tab too, on screen: its text beside the picture it talks of.
    on_screen = (
        "(H, t) => Array.from(document.querySelectorAll('p')).some((e) => { const r ="
        " e.getBoundingClientRect(); return e.textContent.startsWith(t) && e.getClientRects().length > 0"
        " && r.top >= 0 && r.bottom <= innerHeight; })"
    )
    ui.wait_js(on_screen, "Lesson 1 · step 2/4", timeout=10.0)
    time.sleep(NAV_GAP)  # (a Next sooner after the last step change is a double click: ignored)
    ui.click_button("Next ▶")
    ui.wait_snapshot(
        lambda s: (
            s.settings.config.smc.delta_bound == 4.0 and s.status == "paused" and abs(s.t_end - 6.0) < 1e-9
        ),
        timeout=30.0,
        what="step 3: δ = 4, paused at 6 s",
    )
    assert ui.wait_js("(H) => document.body.innerText.includes('step 3 of 4')")
    ui.wait_js(active, "Live plots", timeout=10.0)
    assert (
        ui.dash.view.options.joint.value == ui.dash.view.options.joint.options[2]
    )  # the step shows joint 2, where it happens
    ui.dash.view.options.joint.value = "all"
    ui.select_tab("Controller")


def test_an_exported_page_opens_from_disk_and_draws_the_arms(ui, tmp_path):
    """smc-sim export-html writes one file that Chromium opens from a file:// URL, without a
    server: viser's playback draws the arms (its renderer counts triangles) and the plots load."""
    import contextlib

    from smc_core.cli import main

    out = tmp_path / "run"
    assert main(["run", "--duration", "2", "--out", str(out)]) == 0
    assert main(["export-html", str(out)]) == 0
    page_path = out / "smc-lab.html"
    assert "<iframe" in page_path.read_text()[:5000]
    page = ui.page.context.new_page()  # the module's browser (one Playwright per module)
    try:
        page.goto(page_path.as_uri())
        drawn = "() => window.__viserTestpoints?.rendererInfo?.render?.triangles || 0"
        deadline, triangles = time.monotonic() + 60, 0
        while triangles < 1000 and time.monotonic() < deadline:
            for frame in page.frames:
                with contextlib.suppress(Exception):  # a frame still loading
                    triangles = max(triangles, frame.evaluate(drawn))
            time.sleep(0.5)
        assert triangles >= 1000
        assert page.evaluate("() => document.querySelector('img').naturalWidth") > 1000
    finally:
        page.close()


def test_a_recorded_bundle_reopens_into_the_timeline(restore):
    """Record downloads the run as a zip; Open recording takes that zip back after the run went on:
    the run becomes the recording, paused at its end, its logs the zip's CSVs row for row, and the
    timeline scrubs it."""
    import io
    import zipfile

    from smc_core.live import Pause, Play

    ui = restore
    ui.dash.live.submit(Pause())
    recorded = ui.wait_snapshot(lambda s: s.status == "paused" and s.t_end > 1.5, timeout=20.0, what="paused")
    with ui.page.expect_download(timeout=60_000) as info:
        ui.click_button("Record")
    with zipfile.ZipFile(io.BytesIO(Path(info.value.path()).read_bytes())) as z:
        csvs = {name[:-4]: z.read(name).decode() for name in z.namelist() if name.endswith(".csv")}
    assert set(csvs) == {run.name for run in recorded.runs}

    ui.dash.live.submit(Play())
    ui.wait_snapshot(lambda s: s.t_end > recorded.t_end + 0.5, timeout=20.0, what="the run goes on")
    with ui.page.expect_file_chooser(timeout=20_000) as chooser:
        ui.click_button("Open recording")
    chooser.value.set_files(info.value.path())
    snap = ui.wait_snapshot(lambda s: s.message.startswith("recording"), timeout=30.0, what="opened")
    assert snap.status == "paused" and abs(snap.t_end - (recorded.t_end - snap.settings.config.dt)) < 1e-9
    ui.wait_js("(H) => H.notifications().some((n) => n.includes('Recording opened'))", timeout=10.0)
    for name, text in ui.dash.live.export_csv().items():  # (the run goes on from the last row)
        assert text == csvs[name][: csvs[name].rindex("\n", 0, -1) + 1], name

    assert ui.scrub_to("1"), "scrubbed to 1 s"


def test_the_last_settings_wait_in_the_browser_to_be_restored(restore):
    """A change is kept in the page's localStorage; when the page comes back to a run gone back to
    the defaults meanwhile, it offers "Restore my last settings", which puts the change back."""
    from app.controls.choices import PRESETS

    ui = restore
    ui.set_number("ρ switching", "3")
    ui.wait_snapshot(lambda s: s.settings.config.smc.rho == 3.0, what="ρ = 3 applied")
    ui.wait_js(  # written a second after the change
        """() => {
          const key = Object.keys(localStorage).find((k) => k.endsWith("smc-lab-settings"));
          return key && JSON.parse(localStorage.getItem(key)).config.smc.rho === 3;
        }""",
        timeout=10.0,
    )

    # The page goes away (as a browser closed overnight) while the run goes back to the letter's.
    ui.page.goto("about:blank")
    wait_for(lambda: not ui.dash.server.get_clients(), 10.0, "the page left")
    ui.dash.view.controls.load(PRESETS["Letter, Table 1"]())
    ui.wait_snapshot(lambda s: s.settings.config.smc.rho == 0.1, what="back to the letter's ρ")
    ui.page.goto(ui.dash.url)
    ui.page.evaluate(ui.helpers)
    ui.wait_js("(H) => H.label('dt (control period)') && H.status()", timeout=30.0)
    ui.wait_js("(H) => H.buttons('Restore my last settings').length === 1", timeout=30.0)
    ui.click_button("Restore my last settings")
    ui.wait_snapshot(lambda s: s.settings.config.smc.rho == 3.0, what="ρ = 3 restored")
    ui.wait_js("(H) => H.buttons('Restore my last settings').length === 0", timeout=10.0)
