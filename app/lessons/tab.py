"""Guided lessons in the Lessons tab: pick one, Start, then Next and Previous through its steps.

The lessons are files (`app/lessons/files.py` has their format and reads them). Each step applies
the letter's settings and the steps' changes up to it, runs to its pause, shows its view, and
stands as a card at the top of the plot panel's tabs with its numbers filled in and its claims
checked against the run.
"""

from __future__ import annotations

import logging
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING

from smc_core import SmcError, robots
from smc_core.live import LiveSnapshot, Play, Reset, Unpin

from ..controls.choices import PRESETS
from ..part import Frame, Part
from .claim_words import in_words
from .claims import fill, measure
from .files import FOLDER, TABS, Lesson, read_lessons, shown_view

if TYPE_CHECKING:
    from ..view_api import LessonsView

log = logging.getLogger(__name__)

NAV_GAP = 0.6
"""Least time between two step changes by Next or Previous [s]: a double click, or a presenter's
remote that repeats, moves one step (a second Next 150 ms after the first skipped lesson 1's phase
plane)."""


class Lessons(Part):
    """The lessons in the Lessons tab: pick one, Start, then Next and Previous through its steps."""

    def __init__(self, view: LessonsView, folder: Path = FOLDER) -> None:
        self._view = view
        self._lock = threading.Lock()
        self.lessons, self.problems = read_lessons(folder)
        self.lesson: Lesson | None = None
        self.index = 0
        self._ok = True
        self._moved = -float("inf")
        """When Next, Previous or Start last changed the step (time.monotonic) [s]."""
        self._shown: tuple | None = None
        """What the text shows: (lesson, step index, state), state "started" until the run has been
        seen before the step's pause (after its Reset), then "running", then the seq it was filled
        in from."""
        gui = view.server.gui
        titles = tuple(lesson.title for lesson in self.lessons) or ("(no lessons)",)
        with view.controls.lessons_tab:
            self.choice = gui.add_dropdown("Lesson", titles, initial_value=titles[0], order=-2.0)
            self.nav = gui.add_button_group("Lesson steps", ("Start", "◀ Previous", "Next ▶"), order=-1.9)
            self.text = gui.add_markdown(self._intro(), order=-1.8)
        # The step again at the top of each tab a step may open, above the charts it names, with
        # its checked numbers (a page may open another tab meanwhile: the step is there too).
        self.cards = []
        for name in TABS:
            with view.plot_tabs[name]:
                self.cards.append(gui.add_markdown("", order=-100.0, visible=False))
        with view.plot_tabs[TABS[0]]:
            if self.problems:
                gui.add_markdown(
                    "**Lessons not loaded**  \n" + "  \n".join(f"⚠ {p}" for p in self.problems), order=-1.7
                )
        self.nav.on_click(self._clicked)
        # A presenter's remote sends PageDown and PageUp (debounced as the buttons are: NAV_GAP).
        # They are commands of the panel, so a watching page's are greyed and refused as Space's
        # are (app/access/classroom.py, app/access/guard.py). Not the arrows: they move viser's camera.
        self.keys = {
            "Next ▶": gui.add_command("Next lesson step", hotkey="pagedown", description="Next ▶"),
            "◀ Previous": gui.add_command("Previous lesson step", hotkey="pageup", description="◀ Previous"),
        }
        for choice, key in self.keys.items():
            key.on_trigger(lambda _, choice=choice: self.lesson is not None and self.navigate(choice))
        self.choice.on_update(lambda _: self._picked())
        # A preset, or the defaults, replaces the lesson's settings: the card would speak of a run
        # that is no longer there (it kept "✓ its claim holds" over the letter's run).
        view.controls.apply_preset.on_click(lambda _: self.leave())
        view.controls.defaults.on_click(lambda _: self.leave())

    def _intro(self) -> str:
        lesson = (
            next((x for x in self.lessons if x.title == self.choice.value), None) if self.lessons else None
        )
        if lesson is None:
            return "_no lesson files found_"
        return f"**{lesson.title}**  \n{lesson.shows}  \n_{len(lesson.steps)} steps: press Start._"

    def _picked(self) -> None:
        self.leave()

    def leave(self) -> None:
        """End the lesson: its card goes, the Lessons tab shows the picked lesson's intro, and a
        run still playing to the step's pause plays on (a preset's run stopped at it)."""
        snap = self._view.live.snapshot()
        if self.lesson is not None and snap is not None and snap.playing:
            self._view.live.submit(Play())
        with self._lock:
            self.lesson = None
            self._shown = None
            self.text.content = self._intro()
            for card in self.cards:
                card.visible = False
            self._view.show_plot_view({"card": False})

    def _clicked(self, event) -> None:
        self.navigate(self.nav.value)

    def navigate(self, choice: str) -> None:
        """Start, "Next ▶" or "◀ Previous", as the buttons and the remote's keys give it."""
        # A click while a step is still being set up (an arm takes seconds to load) is ignored: it
        # waited for the lock and then skipped the step being loaded.
        if not self._lock.acquire(blocking=False):
            return
        try:
            if choice != "Start" and time.monotonic() - self._moved < NAV_GAP:
                return  # the same hand's second press: one step per press
            snap = self._view.live.snapshot()
            if choice != "Start" and snap is not None and snap.status == "preparing":
                return  # the step's run is still being set up (an arm's first reference)
            if choice == "Start" or self.lesson is None:
                lesson = next((x for x in self.lessons if x.title == self.choice.value), None)
                if lesson is None:
                    return
                self.lesson, self.index = lesson, 0
                self._view.live.submit(Unpin())  # a pin from another lesson compares nothing here
            else:
                index = self.index + (1 if choice == "Next ▶" else -1)
                if not 0 <= index < len(self.lesson.steps):
                    return  # past either end: the step stays, and its run is not started again
                self.index = index
            self.go(self.lesson, self.index)
            self._moved = time.monotonic()
        finally:
            self._lock.release()

    def go(self, lesson: Lesson, index: int) -> bool:
        """Show step `index` of `lesson`: the letter's settings, then each step's changes up to this
        one (so Previous gives what that step showed), then its run. False if the core refused a
        setting (the page says which)."""
        dash = self._view
        self.lesson, self.index = lesson, index
        robot = next((s.robot for s in reversed(lesson.steps[: index + 1]) if s.robot), "arm3")
        if dash.robot_name != robot:
            title = robots.ROBOTS[robot].title if robot in robots.ROBOTS else robot
            loading = f"**{lesson.title}** · step {index + 1} of {len(lesson.steps)}: _loading the {title}…_"
            self._set_text((loading, loading))  # (Next is ignored until it is ready)
            try:
                dash.change_robot(robot)  # the arm with its own gains, as the Robot menu gives it
            except SmcError as exc:
                failed = f"**{lesson.title}** · step {index + 1}: ⚠ cannot load the {title}: {exc}"
                self._set_text((failed, failed))
                return False
        values = PRESETS["Letter, Table 1"]() if robot == "arm3" else dash.controls.values()
        for step in lesson.steps[: index + 1]:
            values.update(step.settings)
        ok = dash.controls.load(values)
        step = lesson.steps[index]
        if step.run_until is not None:
            dash.live.submit(Reset())
            dash.live.submit(Play(until=step.run_until))
        dash.show_plot_view({**shown_view(lesson, index), "card": True})
        self._ok = ok
        self._shown = (lesson, index, "started")
        self._set_text(self._markdown(lesson, index, None))
        return ok

    def _set_text(self, texts: tuple[str, str]) -> None:
        """The step in the Lessons tab, and as a card above the plots of each tab."""
        self.text.content = texts[0]
        for card in self.cards:
            card.content = texts[1]
            card.visible = True

    def _markdown(self, lesson: Lesson, index: int, snap: LiveSnapshot | None) -> tuple[str, str]:
        """The step's text for the Lessons tab, and the shorter card above the plots; with `snap`
        (its run paused where the step pauses), its numbers filled in and its claims checked
        against that run."""
        step = lesson.steps[index]
        values = measure(snap) if snap is not None else None
        say = fill(step.say, values)
        lines = [f"**{lesson.title}** · step {index + 1} of {len(lesson.steps)}", "", say]
        card = [f"**Lesson {lesson.title.split('.')[0]} · step {index + 1}/{len(lesson.steps)}** · {say}"]
        if step.equation:
            lines += ["", f"`{step.equation}`"]
        if step.run_until is not None:
            lines += ["", f"_It runs from t = 0 and pauses at t = {step.run_until:g} s._"]
            if values is None:
                card.append(f"_running to t = {step.run_until:g} s…_")
        if step.expect and values is not None:
            checks, held = [], 0
            for claim in step.expect:
                try:
                    holds, a, _ = claim.check(values)
                    mark = "✓" if holds else "✗"
                    checks.append(f"{mark} {in_words(claim, a)} (`{claim.text}`)")
                    held += holds
                except (KeyError, ArithmeticError):
                    checks.append(f"– `{claim.text}` (not measured in this run)")
            lines += ["", "Checked on this run:", *(c + "  " for c in checks)]
            # The card names only what does not hold, so that the charts keep the page: the Lessons
            # tab lists every claim with its value.
            failed = [c for c in checks if not c.startswith("✓")]
            if failed:
                card.append(f"Checked on this run: {held} of {len(checks)} hold; " + "; ".join(failed))
            else:
                words = {1: "its claim holds", 2: "both claims hold"}.get(held, f"all {held} claims hold")
                card.append(f"Checked on this run: ✓ {words} (values: Lessons tab)")
        if not self._ok:
            lines += ["", "⚠ a setting of this step was refused (see the notice)."]
            card.append("⚠ a setting of this step was refused (see the notice).")
        return "\n".join(lines), "  \n".join(card)

    def update(self, snap: LiveSnapshot | None) -> None:
        """Fill in the step's numbers once its run has paused where the step pauses (the render
        loop calls this with every snapshot)."""
        shown = self._shown
        if shown is None or snap is None or shown[2] not in ("started", "running"):
            return
        lesson, index, state = shown
        step = lesson.steps[index]
        if step.run_until is None or snap.scrubbing or not snap.runs:
            return
        at_pause = abs(snap.t_end - step.run_until) <= 1.5 * snap.settings.config.dt
        # Not waited for: a step that loads an arm holds the lock for seconds, and the render loop
        # (every page's frames) would wait with it; the next snapshot tries again.
        if not self._lock.acquire(blocking=False):
            return
        try:
            if self._shown is not shown:
                return
            if state == "started":  # the previous step's pause may still be the snapshot
                if snap.t_end < step.run_until - 1.5 * snap.settings.config.dt:
                    self._shown = (lesson, index, "running")
            elif at_pause and snap.status == "paused":
                self._shown = (lesson, index, snap.seq)
                self._set_text(self._markdown(lesson, index, snap))
        finally:
            self._lock.release()

    def draw(self, frame: Frame) -> None:
        self.update(frame.snap)
