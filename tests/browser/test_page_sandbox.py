"""--sandbox in a real browser: a student's page drives a private run that the presenter's run never
sees, and a page that enters the presenter key drives the presenter's run instead."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest
from waiting import wait_for

from app.server.headless import CHROMIUM


@pytest.fixture(scope="module")
def dash() -> Iterator[Any]:
    """A sandbox dashboard (two private runs at most) where pages on this machine are students too."""
    if not CHROMIUM.exists():
        pytest.skip(f"{CHROMIUM} is not installed")
    from app.dashboard import Dashboard

    d = Dashboard(port=0, verbose=False, classroom=True, local_drives=False, sandbox=2)
    try:
        yield d
    finally:
        d.close()


def _rho(live) -> float:
    snap = live.snapshot()
    return -1.0 if snap is None else snap.settings.config.smc.rho


def test_a_student_runs_privately_and_the_key_gives_the_presenters_run(ui):
    dash = ui.dash
    (student,) = wait_for(lambda: sorted(dash.sandbox.views) or None, 20.0, "the page's view")
    assert dash.sandbox.private == {student}
    mine = dash.sandbox.views[student].live
    assert mine is not dash.live
    assert ui.wait_js("(H) => document.body.innerText.includes('Your own run')")

    # The student's change and pause reach its own run only.
    ui.set_number("ρ switching", "3")
    wait_for(lambda: _rho(mine) == 3.0, 10.0, "the student's run takes ρ = 3")
    ui.click_button("Pause")
    wait_for(lambda: mine.snapshot().status == "paused", 10.0, "the student's run paused")
    shared = dash.live.snapshot()
    assert shared.settings.config.smc.rho == 0.1 and shared.status == "running"
    t = shared.t
    wait_for(lambda: dash.live.snapshot().t > t + 0.5, 10.0, "the presenter's run goes on")

    # A second page enters the key: its private run gives way to the presenter's, which it drives.
    page = ui.page.context.new_page()
    try:
        other = type(ui)(page, dash)
        page.goto(dash.url)
        page.evaluate(ui.helpers)
        other.wait_js("(H) => H.label('dt (control period)') && H.status()", timeout=30.0)
        (second,) = wait_for(lambda: sorted(set(dash.sandbox.views) - {student}) or None, 20.0, "a view")
        assert dash.sandbox.views[second].live is not dash.live
        other.set_text_until(  # (typed again if the loaded page dropped a keystroke: CI lost one)
            "Presenter key",
            dash.classroom.key,
            lambda: dash.sandbox.views.get(second) and dash.sandbox.views[second].live is dash.live,
        )
        assert dash.sandbox.private == {student}
        other.wait_js(
            "(H) => document.body.innerText.includes('Driving') && H.label('ρ switching')", timeout=30.0
        )
        other.set_number("ρ switching", "5")
        wait_for(lambda: _rho(dash.live) == 5.0, 10.0, "the presenter's run takes ρ = 5")
        assert _rho(mine) == 3.0 and mine.snapshot().status == "paused"
    finally:
        page.close()
    wait_for(lambda: second not in dash.sandbox.views, 20.0, "the closed page's view is gone")
    assert ui.dash.live.alive and mine.alive
