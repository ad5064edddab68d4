"""Save settings and Load settings in a real browser: the page's round trip, and a bad file refused."""

from __future__ import annotations

import json
from pathlib import Path

from waiting import wait_for

from smc_core.settings_file import loads


def _upload(ui, path: Path) -> None:
    """Give the Load settings button a file, as picking one in the file dialog does."""
    with ui.page.expect_file_chooser(timeout=20_000) as chooser:
        ui.click_button("Load settings")
    chooser.value.set_files(str(path))


def test_saved_settings_load_back_and_a_bad_file_is_refused(ui, tmp_path):
    """Save downloads every setting; after a change, loading that file puts every setting back;
    a file with a negative gain changes nothing and the page says why."""
    with ui.page.expect_download(timeout=20_000) as info:
        ui.click_button("Save settings")
    saved_path = Path(info.value.path())
    saved = loads(saved_path.read_bytes())
    assert saved.config == ui.dash.controls.applied.config

    ui.set_number("ρ switching", "3")
    ui.wait_snapshot(lambda s: s.settings.config.smc.rho == 3.0, what="ρ = 3 applied")
    _upload(ui, saved_path)
    ui.wait_snapshot(lambda s: s.settings.config == saved.config, timeout=20.0, what="the file's settings")
    ui.wait_js("(H) => H.notifications().some((n) => n.includes('Settings loaded'))", timeout=10.0)

    data = json.loads(saved_path.read_text())
    data["config"]["smc"]["beta"] = -2.0
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    before = ui.dash.controls.applied
    _upload(ui, bad)
    text = ui.wait_js("(H) => H.notifications().find((n) => n.includes('Settings not loaded'))", timeout=20.0)
    assert "SmcGains.beta must be > 0" in text
    wait_for(lambda: ui.dash.controls.applied == before, 2.0, "nothing applied")
    assert ui.dash.guard.refused == 0
