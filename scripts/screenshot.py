"""Take the README's screenshots of the dashboard in headless Chromium.

    .venv/bin/python scripts/screenshot.py [--out docs/dashboard.png] [--seconds 8]

The run starts paused and plays from t = 0 once the page is up, so that --seconds is the run's
time. The README's sequence of the instruments:

    --out docs/push.png --seconds 7 --pull 0.06 --pause --controllers "USOSMO-SMC (eq. 9)"
    --out docs/phase-reaching.png --seconds 0.3 --pause --tab "Phase plane" \
        --phase-scale "linear ±0.3 rad (reaching)"
    --out docs/phase-sliding.png --seconds 8 --pause --tab "Phase plane"
    --out docs/zoom-steps.png --seconds 7 --pause --zoom 0.02
    --out docs/pinned.png --pin-at 6 --then "Weak observer (π₁ = 2, π₂ = 4)" --seconds 6 --pause \
        --controllers "USOSMO-SMC (eq. 9)" --joint 3 --scroll "Tracking error"

(all with --width 1280 --height 720 --scale 1.5, the projector's page).

Starts the dashboard on a free loopback port, lets the run go for a few seconds, and saves a PNG.
Needs Debian's chromium (/usr/bin/chromium) and the playwright package.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from playwright.sync_api import sync_playwright
from smc_lab.controls.choices import MENU_WORDS, PRESETS
from smc_lab.dashboard import Dashboard
from smc_lab.server.headless import CHROMIUM, CHROMIUM_ARGS

from smc_core.live import Pause, Pin, Play, Pull, Reset


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("docs/dashboard.png"))
    ap.add_argument("--seconds", type=float, default=8.0, help="simulated time before the picture")
    ap.add_argument("--width", type=int, default=1600)
    ap.add_argument("--height", type=int, default=1000)
    ap.add_argument("--scale", type=float, default=1.0, help="device scale factor (1.5: projector at 150 %%)")
    ap.add_argument("--robot", default="arm3", help="a named arm (default: arm3)")
    ap.add_argument("--presenter", action="store_true", help="presenter view (larger plots and type)")
    ap.add_argument("--joint", type=int, help="show this joint only (1-based)")
    ap.add_argument("--controllers", help="the Controller menu's choice (default: the letter's two)")
    ap.add_argument("--tab", help="open this tab of the plot panel (Live plots, Phase plane, Landscape)")
    ap.add_argument("--phase-scale", help="the phase plane's Scale choice")
    ap.add_argument(
        "--pause", action="store_true", help="pause at --seconds (the picture is of that instant)"
    )
    ap.add_argument(
        "--pull", type=float, metavar="DZ", help="pull the end effectors DZ [m] up from --seconds - 0.6 s on"
    )
    ap.add_argument(
        "--pin-at",
        type=float,
        metavar="T",
        help="pin the run at T s, then apply --then, reset and run to --seconds",
    )
    ap.add_argument("--then", help="a preset applied after pinning")
    ap.add_argument("--scroll", metavar="TITLE", help="scroll the plot panel to the chart titled so")
    ap.add_argument(
        "--zoom",
        type=float,
        metavar="SECONDS",
        help="zoom the torque chart onto its last SECONDS, as a drag-zoom does (opens the Zoom panel)",
    )
    ap.add_argument(
        "--lesson",
        metavar="N.K",
        help="start lesson N at its step K (as Start and Next do) and wait for its pause (1.1: the first)",
    )
    ap.add_argument(
        "--job",
        choices=("landscape", "tune"),
        help="run the Landscape's sweep or the Tune tab's search with its widgets' values, to its end",
    )
    ap.add_argument(
        "--panel-tab", help="open this tab of the control panel (Controller, Observer, Plant, Lessons)"
    )
    ap.add_argument(
        "--set",
        metavar="NAME=VALUE,...",
        help="load these settings first, by name (actuator_lag=0.002,delay=3)",
    )
    args = ap.parse_args()
    dash = Dashboard(port=0, verbose=False, presenter=args.presenter, playing=False)
    if args.robot != "arm3":
        dash.view.robot.value = args.robot  # loads it like the dropdown does
    if args.controllers is not None:
        dash.view.controls.mode.value = args.controllers
    if args.joint is not None:
        dash.view.options.joint.value = dash.view.options.joint.options[args.joint]
    if args.phase_scale is not None:
        dash.view.phase.scale.value = args.phase_scale
    if args.set:
        values = dict(item.split("=", 1) for item in args.set.split(","))
        numbers = {k: v if k in MENU_WORDS or k == "mode" else float(v) for k, v in values.items()}
        dash.view.controls.load(dash.view.controls.values() | numbers)
    try:
        with tempfile.TemporaryDirectory() as profile, sync_playwright() as p:
            browser = p.chromium.launch_persistent_context(
                profile,
                executable_path=str(CHROMIUM),
                args=list(CHROMIUM_ARGS),
                viewport={"width": args.width, "height": args.height},
                device_scale_factor=args.scale,
            )
            try:
                page = browser.new_page()
                page.goto(dash.url)
                page.wait_for_function(
                    "() => window.__viserTestpoints?.rendererInfo?.render?.triangles > 0", timeout=60_000
                )
                if args.tab is not None:
                    page.wait_for_function(
                        "(t) => [...document.querySelectorAll('[role=tab][data-dock-tab]')].some((e) => "
                        "e.title === t)",
                        arg=args.tab,
                        timeout=60_000,
                    )
                    page.locator(f'[role=tab][data-dock-tab][title="{args.tab}"]').click()
                if args.panel_tab is not None:
                    page.get_by_role("tab", name=args.panel_tab, exact=True).click()
                if args.lesson is not None:
                    number, step = (int(x) for x in args.lesson.split("."))
                    lesson = dash.view.lessons.lessons[number - 1]
                    dash.view.lessons.go(lesson, step - 1)
                    until = lesson.steps[step - 1].run_until
                    if until is not None:
                        _run_to(dash, until)
                        time.sleep(1.5)  # the pause, then the text filled in from it
                    args.seconds = 0.0
                else:
                    dash.live.submit(Play())  # from t = 0 once the page is ready: --seconds is the run's time
                if args.pin_at is not None:
                    _run_to(dash, args.pin_at)
                    dash.live.submit(Pin())
                    if args.then:
                        dash.view.controls.load(PRESETS[args.then]())
                        if args.controllers is not None:  # the preset sets the Controller menu too
                            dash.view.controls.mode.value = args.controllers
                    dash.live.submit(Reset())
                    time.sleep(0.5)
                if args.pull is not None:
                    _run_to(dash, args.seconds - 0.6)
                    ee = dash.live.snapshot().runs[0].ee
                    dash.live.submit(Pull((ee[0], ee[1], ee[2] + args.pull), 300.0))
                _run_to(dash, args.seconds)
                if args.job is not None:
                    job = getattr(dash.view, args.job)
                    job.start()
                    job.wait(600.0)
                if args.pause:
                    dash.live.submit(Pause())
                    time.sleep(1.0)
                if args.scroll:
                    page.evaluate(
                        "(t) => Object.values(window.__viserTestpoints?.uplots || {}).find((e) => e?.chart"
                        " && (e.chart.root.querySelector('.u-title')?.textContent || '').startsWith(t))"
                        "?.chart.root.scrollIntoView({block: 'end'})",
                        args.scroll,
                    )
                if args.zoom is not None:
                    page.evaluate(
                        "(w) => { const e = Object.values(window.__viserTestpoints.uplots).find((x) =>"
                        " (x.chart.root.querySelector('.u-title')?.textContent || '').startsWith('Torques'));"
                        " const x = e.chart.data[0], t1 = x[x.length - 1] - 0.1;"
                        " e.chart.setScale('x', {min: t1 - w, max: t1}); }",
                        args.zoom,
                    )
                    time.sleep(3.0)  # the page reports it, the server sends that page the detail
                time.sleep(1.5)  # let software WebGL draw a few more frames
                # The "software WebGL" toast is about the test machine, not the app: close it.
                page.evaluate(
                    "() => document.querySelectorAll('.mantine-Notification-closeButton, "
                    "button[class*=Notification] ').forEach(b => b.click())"
                )
                time.sleep(0.5)
                args.out.parent.mkdir(parents=True, exist_ok=True)
                page.screenshot(path=str(args.out))
                print(f"wrote {args.out}")
            finally:
                browser.close()
    finally:
        dash.close()


def _run_to(dash: Dashboard, t: float) -> None:
    """Wait until the run has got to t [s] (at most two minutes; it may have got further)."""
    deadline = time.time() + 120
    while (dash.live.snapshot() is None or dash.live.snapshot().t_end < t) and time.time() < deadline:
        time.sleep(0.02)


if __name__ == "__main__":
    main()
