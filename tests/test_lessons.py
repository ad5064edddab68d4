"""Lessons: the shipped files load, every step of every lesson applies, bad files are reported."""

from __future__ import annotations

from pathlib import Path

import pytest
from waiting import wait_for

from app.lessons.files import read_lessons
from smc_core.live import LiveRun, LiveSettings, Play
from smc_core.simulation import SimConfig


def test_the_shipped_lessons_load_and_the_readme_counts_them():
    """Every lesson file loads (each step shows a chart of what it quotes: read_lesson checks),
    and the README and the docs' front page say how many there are."""
    lessons, problems = read_lessons()
    assert problems == []
    assert len(lessons) >= 7 and all(3 <= len(lesson.steps) <= 6 for lesson in lessons)
    words = ["zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten", "eleven"]
    root = Path(__file__).resolve().parents[1]
    for page in (root / "README.md", root / "docs" / "index.md"):
        assert f"{words[len(lessons)]} guided lessons" in page.read_text(), page


def test_a_bad_lesson_file_is_reported_and_the_others_load(tmp_path):
    (tmp_path / "a-good.toml").write_text('title = "Good"\nshows = "x"\n[[step]]\nsay = "hello"\n')
    (tmp_path / "b-broken.toml").write_text('title = "Broken\n')
    (tmp_path / "c-typo.toml").write_text('title = "T"\n[[step]]\nsay = "s"\nsettings = { bta = 1 }\n')
    (tmp_path / "d-mode.toml").write_text('title = "T"\n[[step]]\nsay = "s"\nsettings = { mode = "pid" }\n')
    lessons, problems = read_lessons(tmp_path)
    assert [lesson.title for lesson in lessons] == ["Good"]
    assert len(problems) == 3
    assert problems[0].startswith("b-broken.toml: not a readable TOML file")
    assert "unknown setting 'bta'" in problems[1] and "mode must be one of" in problems[2]


def test_a_step_that_quotes_a_number_must_show_its_chart_beside_the_card(tmp_path):
    """A quoted metric with none of the charts that draw it among the step's first two (the two a
    projected page shows beside the card) is refused, saying which. On the tab a step opens (the
    phase plane is the picture there) the live charts are not asked for; a step that names no tab
    is checked as on the Live plots (after a Previous, the page may show them)."""
    head = 'title = "T"\nshows = "x"\n[[step]]\nrun_until = 2.0\n'
    quote = 'say = "e = {smc.rms_error:.2g}"\n'
    phase = head + 'say = "{smc.reach_time:.2f} s"\nview = { tab = "Phase plane", charts = ["tau"] }\n'
    (tmp_path / "a-unseen.toml").write_text(head + quote + 'view = { charts = ["tau"] }\n')
    (tmp_path / "b-third.toml").write_text(head + quote)  # the default four: the error chart is 4th
    (tmp_path / "c-phase.toml").write_text(phase)
    (tmp_path / "d-shown.toml").write_text(head + quote + 'view = { charts = ["error", "delta", "tau"] }\n')
    after = '[[step]]\nrun_until = 3.0\nsay = "{smc.reach_time:.2f} s"\n'
    (tmp_path / "e-after.toml").write_text(phase + after)
    lessons, problems = read_lessons(tmp_path)
    assert [lesson.path.name for lesson in lessons] == ["c-phase.toml", "d-shown.toml"]
    assert "step 1: quotes smc.rms_error, but none of the charts that draw it (error)" in problems[0]
    assert "(it shows delta, estimate, tau, error" in problems[1]
    assert problems[2].startswith("e-after.toml, step 2: quotes smc.reach_time")


def test_play_until_pauses_at_that_instant(model):
    run = LiveRun(LiveSettings(config=SimConfig(duration=3.0)), model.copy(), playing=False).start()
    try:
        wait_for(lambda: run.snapshot() is not None and run.snapshot().status == "paused")
        run.submit(Play(until=0.25))
        snap = wait_for(lambda: (s := run.snapshot()).status == "paused" and s.t_end > 0 and s, 10.0)
        assert snap.t_end == pytest.approx(0.25) and not snap.playing
    finally:
        run.stop()


def test_every_step_of_every_lesson_applies_as_written(dash):
    """Each step's settings and view are in force after it (on the step's arm), none is refused."""
    for lesson in dash.view.lessons.lessons:
        for i, step in enumerate(lesson.steps):
            assert dash.view.lessons.go(lesson, i), (lesson.title, i)
            applied = dash.view.controls.values()
            for key, value in step.settings.items():
                assert applied[key] == value, (lesson.title, i, key)
            assert dash.view.robot.value == (step.robot or dash.view.robot.value)
            view = step.view
            if "joint" in view:
                joint = dash.view.options.joint
                assert joint.value == joint.options[view["joint"]], (lesson.title, i)
            if "phase_scale" in view:
                assert dash.view.phase.scale.value == view["phase_scale"], (lesson.title, i)
            if "hold" in view:
                assert dash.view.options.hold.value == view["hold"], (lesson.title, i)
            if "charts" in view:  # in the step's order, the panel's too
                assert dash.view.options.shown_charts() == tuple(view["charts"]), (lesson.title, i)
                assert dash.view.plots.view.charts == tuple(view["charts"]), (lesson.title, i)
    dash.view.robot.value = "arm3"


def test_a_lesson_card_keeps_the_presenter_s_charts_as_tall_as_the_plain_view_s(dash):
    """Presenter view turned on mid-lesson (a wider panel, taller charts) keeps the step's charts, as
    tall as in the plain view, so that its first two stand beside the card; leaving the lesson gives
    the presenter's taller charts back."""
    view, lessons = dash.view, dash.view.lessons
    lesson = next(x for x in lessons.lessons if x.path.name.startswith("3-"))

    def heights(charts) -> list[float]:  # [CSS px] of these charts, once built as the view says
        def built():
            handles, layout = getattr(view.plots, "handles", {}), view.plots._layout
            return (
                layout is not None and layout.view == view.plots.view and tuple(handles) == charts and handles
            )

        handles = wait_for(built, 10.0, lambda: f"{charts} built ({view.plots.view})")
        return [view.plots.width / h.aspect for h in handles.values()]

    from app.lessons.files import shown_view

    step = tuple(shown_view(lesson, 1)["charts"])
    try:
        assert lessons.go(lesson, 1)
        plain = heights(step)
        view.presenter.value = True  # (mid-lesson: the step's charts stay, as tall as they were)
        wait_for(lambda: view.plots.view.presenter, 10.0, "presenter view")
        assert heights(step) == pytest.approx(plain)
        lessons.choice.value = lessons.choice.options[1]  # another pick ends the lesson
        lessons._picked()
        assert all(a > b * 1.2 for a, b in zip(heights(step), plain))
    finally:
        view.presenter.value = False


def test_a_second_next_while_an_arm_loads_is_ignored_not_a_skipped_step(dash):
    """Next to lesson 6's Panda step loads an arm for seconds; a second Next meanwhile is ignored
    (it used to wait, then skip the Panda step), and the text says the arm is loading at once."""
    import threading
    import time

    lesson = next(x for x in dash.view.lessons.lessons if x.path.name.startswith("6-"))
    try:
        dash.view.lessons.go(lesson, 0)
        dash.view.lessons.nav._impl.value = "Next ▶"  # what a click on Next ▶ sets
        first = threading.Thread(target=dash.view.lessons._clicked, args=(None,))
        first.start()
        cards = dash.view.lessons.cards
        loading = "loading the Franka Emika Panda"
        wait_for(lambda: all(loading in c.content for c in cards), 10.0, "loading shown")
        started = time.monotonic()
        dash.view.lessons._clicked(None)  # the impatient second click
        assert time.monotonic() - started < 0.5  # it did not wait for the first
        first.join(60.0)
        assert dash.view.lessons.index == 1 and dash.view.robot.value == "panda"
    finally:
        dash.view.robot.value = "arm3"


def _press(button, value: str | None = None) -> None:
    """What a click on a button (of a group: `value`) does: its callbacks, in order."""
    if value is not None:
        button._impl.value = value
    for callback in list(button._impl.update_cb):
        callback(None)


def test_a_double_click_on_next_moves_one_step(dash):
    """Two presses of Next 150 ms apart (a nervous hand, a remote that repeats) move one step; the
    next press after NAV_GAP moves the next (V4: the double click skipped lesson 1's phase plane)."""
    import time

    from app.lessons.tab import NAV_GAP

    lessons = dash.view.lessons
    lessons.choice.value = lessons.choice.options[0]
    _press(lessons.nav, "Start")
    assert lessons.index == 0
    time.sleep(NAV_GAP)
    _press(lessons.nav, "Next ▶")
    time.sleep(0.15)
    _press(lessons.nav, "Next ▶")
    assert lessons.index == 1
    time.sleep(NAV_GAP)
    _press(lessons.nav, "Next ▶")
    assert lessons.index == 2
    lessons.leave()


def test_a_step_without_claims_drops_running_to_at_its_pause(dash):
    """A step that runs to a pause but quotes and claims nothing (lesson 7's first) loses its
    "running to t = …" once the run has paused there (V3: it stayed for 90 s)."""
    lessons = dash.view.lessons
    lesson, index = next(
        (x, i)
        for x in lessons.lessons
        for i, step in enumerate(x.steps)
        if step.run_until is not None and not step.checked() and step.robot is None and i == 0
    )
    assert lessons.go(lesson, index)
    assert all("running to" in c.content for c in lessons.cards)
    wait_for(lambda: not any("running to" in c.content for c in lessons.cards), 60.0, "the card at the pause")
    snap = dash.view.live.snapshot()
    assert snap.status == "paused" and abs(snap.t_end - lesson.steps[index].run_until) < 0.01
    lessons.leave()


def test_a_preset_ends_the_lesson_and_its_card(dash):
    """Apply preset, or Reset to defaults, during a lesson leaves it: no card stays over a run that
    is no longer the step's (V11: "✓ its claim holds" over the letter's run)."""
    lessons, controls = dash.view.lessons, dash.view.controls
    for button in (controls.apply_preset, controls.defaults):
        assert lessons.go(lessons.lessons[0], 2)
        assert all(c.visible for c in lessons.cards)
        _press(button)
        assert lessons.lesson is None and not any(c.visible for c in lessons.cards), button.label
        assert "press Start" in lessons.text.content


def test_a_hostile_lesson_file_is_listed_and_the_others_load(tmp_path):
    """Nested 60 000 deep (RecursionError stopped the dashboard's start), a FIFO (it hung the start),
    a link to /dev/zero (MemoryError), a 20 MB title (sent to every page): each is one line in the
    tab's list, and the good lesson loads."""
    import os

    (tmp_path / "a-good.toml").write_text('title = "Good"\nshows = "x"\n[[step]]\nsay = "hello"\n')
    (tmp_path / "b-deep.toml").write_text("title = " + "[" * 60_000 + "]" * 60_000 + "\n")
    os.mkfifo(tmp_path / "c-fifo.toml")
    (tmp_path / "d-zero.toml").symlink_to("/dev/zero")
    (tmp_path / "e-title.toml").write_text('title = "' + "x" * 150_000 + '"\n[[step]]\nsay = "s"\n')
    lessons, problems = read_lessons(tmp_path)
    assert [lesson.title for lesson in lessons] == ["Good"]
    assert len(problems) == 4, problems
    assert "nested too deep" in problems[0]
    assert "not a regular file" in problems[1] and "not a regular file" in problems[2]
    assert "the title is at most 120 characters" in problems[3]


def test_a_loaded_point_is_a_before_and_after_over_the_same_seconds(dash):
    """Load point (a landscape's or a front's) pins the run as it was, takes the point's gains and
    runs again from 0 to the instant the run had reached, where it pauses: the pinned run and the
    new one cover the same seconds (V1, V13: the run went on from 8 s to 16 s beside a pin of 0-8 s)."""
    from smc_core.live import Play, Reset

    live, controls = dash.view.live, dash.view.controls
    live.submit(Reset())
    live.submit(Play(until=1.5))
    wait_for(
        lambda: (s := live.snapshot()).status == "paused" and abs(s.t_end - 1.5) < 1e-6, 30.0, "t = 1.5 s"
    )
    from app.controls.panel import load_point_compared

    done = load_point_compared(controls, {"pi2": 20.0})
    assert "pinned" in done and "1.5 s" in done, done
    wait_for(lambda: live.snapshot().playing, 10.0, "the point's run playing")
    again = load_point_compared(controls, {"pi2": 20.0})  # a double click, mid-way
    assert "1.5 s" in again, again  # the same instant, not a run on past the pin
    snap = wait_for(
        lambda: (
            (s := live.snapshot()).status == "paused"
            and abs(s.t_end - 1.5) < 1e-6
            and s.settings.config.observer.pi2 == 20.0
            and s
        ),
        30.0,
        "the point's run, paused at 1.5 s",
    )
    assert all(r.pinned is not None for r in snap.runs)
    dash.view.controls.load(dash.view.controls.values() | {"pi2": 60.0})
    from smc_core.live import Unpin

    live.submit(Unpin())


def test_a_presenters_remote_steps_the_lesson_once_per_press(dash):
    """PageDown and PageUp (a presenter's remote) are Next and Previous: a press moves one step, a
    repeat within NAV_GAP moves none, and they do nothing outside a lesson."""
    import time

    from app.lessons.tab import NAV_GAP

    lessons = dash.view.lessons

    def press(choice: str) -> None:
        for callback in list(lessons.keys[choice]._impl.trigger_cb):
            callback(None)

    lessons.leave()
    press("Next ▶")
    assert lessons.lesson is None
    assert lessons.go(lessons.lessons[0], 0)
    lessons._moved = time.monotonic() - NAV_GAP
    press("Next ▶")
    press("Next ▶")  # the remote's key repeat
    assert lessons.index == 1
    time.sleep(NAV_GAP)
    press("◀ Previous")
    assert lessons.index == 0
    time.sleep(NAV_GAP)
    calls = []
    go, lessons.go = lessons.go, lambda *a: calls.append(a) or True
    try:
        press("◀ Previous")  # before the first step: nothing, the run is not started again
        assert lessons.index == 0 and calls == []
    finally:
        lessons.go = go
    lessons.leave()


def test_a_search_from_the_page_tunes_only_the_laws_its_gains_belong_to(dash):
    """With all four laws running, the Tune tab searches β, Γ and ρ for the three sliding-mode laws
    and leaves the computed-torque PD out, saying why (V12: its 95 identical front points), and its
    picture names the real arm's effects the plant had (V14: 'nominal plant' under a 3-period
    delay)."""
    from app.search.tune import _lead

    view, controls = dash.view, dash.view.controls
    try:
        assert controls.load(controls.values() | {"mode": "all", "actuator_lag": 0.002, "delay": 3})
        _, spec = view.tune._prepare()
        assert "ctc" not in spec.controllers and {"smc", "usosmo"} <= set(spec.controllers)
        assert view.tune._left_out_words() == ["CTC-PD: not searched (it uses none of β, Γ and ρ)"]
        assert view.tune._effects == "τ_a = 0.002 s, k_τ = 3 control periods"
        view.tune.run.disabled, view.tune.cancel.disabled = False, True  # (as if it had ended)
    finally:
        controls.load(controls.values() | {"mode": "compare", "actuator_lag": 0.0, "delay": 0})
    lines = [
        "SMC: 9 points",
        "SMC's front dominates 0% of USOSMO-SMC's front",
        "USOSMO-SMC's front dominates 100% of SMC's front",
    ]
    assert _lead(lines)[0].startswith("USOSMO-SMC's front dominates")
