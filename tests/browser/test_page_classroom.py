"""Classroom roles in a real browser: a watching page's controls are greyed out and change nothing
on the server, its downloads still work; the presenter key makes the same page drive."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from waiting import wait_for

from app.server.headless import CHROMIUM
from smc_core.settings_file import loads


@pytest.fixture(scope="module")
def dash() -> Iterator[Any]:
    """A classroom dashboard where pages on this machine watch too (as with `--classroom`)."""
    if not CHROMIUM.exists():
        pytest.skip(f"{CHROMIUM} is not installed")
    from app.dashboard import Dashboard

    d = Dashboard(port=0, verbose=False, classroom=True, local_drives=False)
    try:
        yield d
    finally:
        d.close()


SLIDER = "H.row(t)?.querySelector('[role=slider]')?.getAttribute('aria-disabled')"
DISABLED = f"(H, t) => {SLIDER} === 'true'"
ENABLED = f"(H, t) => {SLIDER} === 'false'"


def test_a_watching_page_is_greyed_out_until_it_enters_the_key(ui):
    dash = ui.dash
    (client_id,) = wait_for(lambda: dash.classroom.watching() or None, 10.0, "the page watches")
    ui.wait_js(DISABLED, "β slope")
    ui.wait_js("(H) => H.buttons('Reset').length === 1 && H.buttons('Reset')[0].disabled")
    assert ui.wait_js("(H) => document.body.innerText.includes('Watching')")
    start = dash.view.controls.applied.config.smc.beta

    # viser leaves a slider's number box editable even when the slider is disabled: what is typed
    # there is refused on the server, and the box shows the value in force again.
    refused = dash.guard.refused
    ui.set_number("β slope", "7")
    wait_for(lambda: dash.guard.refused > refused, 10.0, "the watcher's change refused")
    ui.wait_js("(H, v) => H.numberInput('β slope').value === v", f"{start:g}")
    assert dash.view.controls.applied.config.smc.beta == start

    # The downloads stay open to a watcher: taking the run home changes nothing on the server.
    assert ui.js("(H) => H.buttons('Record')[0].disabled") is False
    with ui.page.expect_download(timeout=20_000) as info:
        ui.click_button("Save settings")
    assert loads(Path(info.value.path()).read_bytes()).config == dash.view.controls.applied.config

    ui.set_text_until("Presenter key", dash.classroom.key, lambda: dash.classroom.may_drive(client_id))
    ui.wait_js(ENABLED, "β slope")
    assert ui.wait_js("(H) => document.body.innerText.includes('Driving')")
    ui.set_number("β slope", "7")
    wait_for(lambda: dash.view.controls.applied.config.smc.beta == 7.0, 10.0, "the presenter's change")
