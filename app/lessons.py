"""Guided lessons: data files (app/lessons/*.toml) read at start, stepped through in the Lessons tab.

A lesson file:

    title = "Why the conventional SMC chatters"
    shows = "One sentence: what the lesson shows."

    [[step]]
    say = "Two or three sentences: what to watch, and why."
    equation = "τ = H₀ (φ̈_d − β ė − Γ s − (δ + ρ) sign(s)) + V₀ φ̇ + G₀"   # optional
    settings = { mode = "smc", delta_bound = 16.0 }   # optional: a preset's keys (see below)
    run_until = 3.0     # optional: start over from t = 0 and pause at this time [s]
    robot = "ur5"       # optional: switch the arm first (its own gains, then `settings`)
    expect = ["usosmo.rms_error < 1e-5", "smc.torque_tv / usosmo.torque_tv > 50"]   # optional
    view = { tab = "Phase plane", phase_joint = 2, phase_scale = "linear ±0.03 rad", hold = true }

`view` (optional) sets what the page shows for the step: the plot panel's tab (Live plots, Phase
plane, Landscape), which charts it shows (`charts`, a list of delta, estimate, tau, error, s,
tau_ext), the charts' joint (`joint`, 1-based, or 0 for all), the phase plane's joint and scale
(one of its Scale menu's entries), and whether the linear charts hold their y scales.

`expect` lists what the step's run must show when it pauses, as claims over the Live metrics
(app/claims.py has the syntax), and `say` may quote the run's numbers as placeholders such as
`{smc.reach_time:.2f}`, filled in when the run pauses. Both need `run_until`. The page lists the
claims under the text with their measured values; tests/test_lesson_claims.py runs every step of
every shipped lesson headless and fails, naming the lesson, the step and the value, on a claim
that its run does not bear out.

`settings` takes the keys of a preset (app/choices.py), each with a value, never a menu's words:
every gain's name ("beta", "pi2", "disturbance_scale", "actuator_lag", ...), each menu's (with its
value: "switching" sign, tanh or fraction, "velocity" exact, difference or filtered),
and the run's own settings, declared in `smc_core.run_settings` with the values each takes:
"mode" ("compare", "smc", ...), "dt" [s] (0.001), "task" ("cartesian" or "joint"), "speed",
"window" [s], "loop" and "friction" (true or false). Starting a lesson puts the letter's settings back first;
each step then changes only what it names. A file that does not parse, or names an unknown key, is
listed in the tab with the reason; the other lessons load.
"""

from __future__ import annotations

import logging
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

from smc_core import NUMBERS, ConfigError, SmcError, robots
from smc_core.live import LiveSnapshot, Play, Reset, Unpin
from smc_core.run_settings import RUN_SETTINGS, SHOWN
from smc_core.user_files import read_text

from .charts import CHARTS, PlotView
from .choices import MENU_WORDS, PRESETS
from .claims import PLACEHOLDER, Claim, ClaimError, fill, measure, placeholders
from .part import Frame, Part

if TYPE_CHECKING:
    from .parts import LessonsView

log = logging.getLogger(__name__)

MAX_LESSON_BYTES = 200_000
"""Largest lesson file read (the shipped ones are 2-4 kB)."""
MAX_TITLE = 120
"""Longest lesson title [characters]: titles are the Lesson menu's options, sent to every page (a
20 MB title closed the socket of the page that picked it)."""
MAX_TEXT = 4000
"""Longest text of a step or of `shows` [characters]."""
FOLDER = Path(__file__).parent / "lessons"
"""Where the lessons ship (one file per lesson, read in name order)."""
STEP_KEYS = {"say", "equation", "settings", "run_until", "robot", "expect", "view"}
TABS = ("Live plots", "Phase plane", "Landscape")
DEFAULT_SCALE = "symlog, 1 µrad to 0.3 rad"
"""The phase plane's scale when a step names none (its menu's first entry)."""
"""The plot panel's tabs, which a step's view may open."""


class LessonError(ValueError):
    """A lesson file that cannot be used (its path and the reason are in the message)."""


@dataclass(frozen=True)
class Step:
    say: str
    equation: str = ""
    settings: dict[str, Any] = field(default_factory=dict)
    run_until: float | None = None
    robot: str | None = None
    expect: tuple[Claim, ...] = ()
    """What the run must show at its pause (checked by the tests, shown on the page)."""
    view: dict[str, Any] = field(default_factory=dict)
    """What the page shows: tab, joint, phase_joint, phase_scale, hold."""

    def checked(self) -> bool:
        """Whether the step quotes or claims anything of its run."""
        return bool(self.expect) or bool(PLACEHOLDER.search(self.say))


@dataclass(frozen=True)
class Lesson:
    title: str
    shows: str
    steps: tuple[Step, ...]
    path: Path


def read_lesson(path: Path) -> Lesson:
    """One lesson file; LessonError naming the file and the problem."""
    try:
        text = read_text(path, MAX_LESSON_BYTES, "lesson")
    except ConfigError as exc:  # a FIFO, a link to a device, a file too large
        raise LessonError(f"{path.name}: cannot be read ({exc})") from None
    try:
        data = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, RecursionError) as exc:  # (tomllib recurses into nesting)
        reason = "nested too deep" if isinstance(exc, RecursionError) else str(exc)
        raise LessonError(f"{path.name}: not a readable TOML file ({reason})") from None
    unknown = set(data) - {"title", "shows", "step"}
    if unknown:
        raise LessonError(f"{path.name}: unknown key {sorted(unknown)[0]!r}")
    title, shows, steps = data.get("title"), data.get("shows", ""), data.get("step", [])
    if not isinstance(title, str) or not title.strip() or not isinstance(shows, str):
        raise LessonError(f"{path.name}: needs a title (and shows, a sentence)")
    if len(title) > MAX_TITLE or len(shows) > MAX_TEXT:
        raise LessonError(f"{path.name}: the title is at most {MAX_TITLE} characters, shows {MAX_TEXT}")
    if not isinstance(steps, list) or not 1 <= len(steps) <= 8:
        raise LessonError(f"{path.name}: needs 1 to 8 [[step]] tables")
    return Lesson(title.strip(), shows.strip(), tuple(_step(path, i, s) for i, s in enumerate(steps)), path)


def _step(path: Path, i: int, data: Any) -> Step:
    where = f"{path.name}, step {i + 1}"
    if not isinstance(data, dict):
        raise LessonError(f"{where}: not a table")
    unknown = set(data) - STEP_KEYS
    if unknown:
        raise LessonError(f"{where}: unknown key {sorted(unknown)[0]!r}")
    say, equation = data.get("say"), data.get("equation", "")
    if not isinstance(say, str) or not say.strip() or not isinstance(equation, str):
        raise LessonError(f'{where}: needs say = "..." (and equation, if any, as text)')
    if len(say) > MAX_TEXT or len(equation) > MAX_TEXT:
        raise LessonError(f"{where}: say and equation are at most {MAX_TEXT} characters each")
    settings = data.get("settings", {})
    if not isinstance(settings, dict):
        raise LessonError(f"{where}: settings must be a table")
    for key, value in settings.items():
        if key in NUMBERS:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise LessonError(f"{where}: {key} must be a number")
        elif key in MENU_WORDS:
            if value not in MENU_WORDS[key].values():
                raise LessonError(f"{where}: {key} must be one of {', '.join(MENU_WORDS[key].values())}")
        elif key in SHOWN:
            try:
                settings[key] = RUN_SETTINGS[key].check(value)  # (a value, not a menu's words)
            except ConfigError as exc:
                raise LessonError(f"{where}: {exc}") from None
        else:
            raise LessonError(f"{where}: unknown setting {key!r}")
    run_until = data.get("run_until")
    if run_until is not None and (
        isinstance(run_until, bool) or not isinstance(run_until, (int, float)) or not 0 < run_until <= 20
    ):
        raise LessonError(f"{where}: run_until must be a time in (0, 20] s")
    robot = data.get("robot")
    if robot is not None and robot not in robots.ROBOTS:
        raise LessonError(f"{where}: robot must be one of {', '.join(robots.ROBOTS)}")
    expect = data.get("expect", [])
    if not isinstance(expect, list) or not all(isinstance(x, str) for x in expect):
        raise LessonError(f'{where}: expect must be a list of claims, such as ["smc.rms_error > 1e-3"]')
    try:
        claims = tuple(Claim.parse(x) for x in expect)
        placeholders(say)
    except ClaimError as exc:
        raise LessonError(f"{where}: {exc}") from None
    step = Step(say.strip(), equation.strip(), dict(settings), run_until, robot, claims, _view(where, data))
    if step.checked() and run_until is None:
        raise LessonError(f"{where}: a step that quotes or claims its run's numbers needs run_until")
    return step


def _view(where: str, data: dict) -> dict[str, Any]:
    from .phase import SCALES

    view = data.get("view", {})
    if not isinstance(view, dict):
        raise LessonError(f'{where}: view must be a table, such as {{ tab = "Phase plane" }}')
    for key, value in view.items():
        if key == "tab":
            ok = value in TABS
        elif key in ("joint", "phase_joint"):
            ok = type(value) is int and 0 <= value <= 7 and (key == "joint" or value >= 1)
        elif key == "phase_scale":
            ok = value in SCALES
        elif key == "hold":
            ok = isinstance(value, bool)
        elif key == "charts":
            ok = isinstance(value, list) and len(value) > 0
            ok = ok and all(type(v) is str and v in CHARTS for v in value)
        else:
            raise LessonError(
                f"{where}: unknown view key {key!r} (tab, charts, joint, phase_joint, phase_scale, hold)"
            )
        if not ok:
            raise LessonError(f"{where}: view {key} = {value!r} is not one of its choices")
    return dict(view)


def read_lessons(folder: Path = FOLDER) -> tuple[list[Lesson], list[str]]:
    """Every lesson of the folder (in name order), and a line for each file that could not be read."""
    lessons, problems = [], []
    for path in sorted(folder.glob("*.toml")):
        try:
            lessons.append(read_lesson(path))
        except LessonError as exc:
            log.warning("lesson skipped: %s", exc)
            problems.append(str(exc))
    return lessons, problems


class Lessons(Part):
    """The lessons in the Lessons tab: pick one, Start, then Next and Previous through its steps."""

    def __init__(self, view: LessonsView, folder: Path = FOLDER) -> None:
        self._view = view
        self._lock = threading.Lock()
        self.lessons, self.problems = read_lessons(folder)
        self.lesson: Lesson | None = None
        self.index = 0
        self._ok = True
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
        with view.plots_tab:  # the step again above the charts it names, with its checked numbers
            self.card = gui.add_markdown("", order=-100.0, visible=False)
            if self.problems:
                gui.add_markdown(
                    "**Lessons not loaded**  \n" + "  \n".join(f"⚠ {p}" for p in self.problems), order=-1.7
                )
        self.nav.on_click(self._clicked)
        self.choice.on_update(lambda _: self._picked())

    def _intro(self) -> str:
        lesson = (
            next((x for x in self.lessons if x.title == self.choice.value), None) if self.lessons else None
        )
        if lesson is None:
            return "_no lesson files found_"
        return f"**{lesson.title}**  \n{lesson.shows}  \n_{len(lesson.steps)} steps: press Start._"

    def _picked(self) -> None:
        with self._lock:
            self.lesson = None
            self._shown = None
            self.text.content = self._intro()
            self.card.visible = False

    def _clicked(self, event) -> None:
        choice = self.nav.value
        # A click while a step is still being set up (an arm takes seconds to load) is ignored: it
        # waited for the lock and then skipped the step being loaded.
        if not self._lock.acquire(blocking=False):
            return
        try:
            if choice == "Start" or self.lesson is None:
                lesson = next((x for x in self.lessons if x.title == self.choice.value), None)
                if lesson is None:
                    return
                self.lesson, self.index = lesson, 0
                self._view.live.submit(Unpin())  # a pin from another lesson compares nothing here
            elif choice == "Next ▶":
                self.index = min(self.index + 1, len(self.lesson.steps) - 1)
            else:
                self.index = max(self.index - 1, 0)
            self.go(self.lesson, self.index)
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
        # Each step's view from a plain one (Previous shows what that step showed); the tab only
        # where this step names it (a page may have opened another since).
        view: dict[str, Any] = {"joint": 0, "hold": False, "phase_joint": 1, "phase_scale": DEFAULT_SCALE}
        view["charts"] = list(PlotView().charts)
        for earlier in lesson.steps[: index + 1]:
            view.update({k: v for k, v in earlier.view.items() if k != "tab"})
        view.update({k: v for k, v in step.view.items() if k == "tab"})
        dash.show_plot_view(view)
        self._ok = ok
        self._shown = (lesson, index, "started")
        self._set_text(self._markdown(lesson, index, None))
        return ok

    def _set_text(self, texts: tuple[str, str]) -> None:
        """The step in the Lessons tab, and as a card above the plots."""
        self.text.content, self.card.content = texts
        self.card.visible = True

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
            checks = []
            for claim in step.expect:
                try:
                    holds, a, _ = claim.check(values)
                    checks.append(f"{'✓' if holds else '✗'} `{claim.text}` ({claim.left.text} = {a:.3g})")
                except (KeyError, ZeroDivisionError):
                    checks.append(f"– `{claim.text}` (not measured in this run)")
            lines += ["", "Checked on this run:", *(c + "  " for c in checks)]
            card.append("Checked on this run: " + "; ".join(checks))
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
        if not step.checked() or step.run_until is None or snap.scrubbing or not snap.runs:
            return
        at_pause = abs(snap.t_end - step.run_until) <= 1.5 * snap.settings.config.dt
        with self._lock:
            if self._shown is not shown:
                return
            if state == "started":  # the previous step's pause may still be the snapshot
                if snap.t_end < step.run_until - 1.5 * snap.settings.config.dt:
                    self._shown = (lesson, index, "running")
            elif at_pause and snap.status == "paused":
                self._shown = (lesson, index, snap.seq)
                self._set_text(self._markdown(lesson, index, snap))

    def draw(self, frame: Frame) -> None:
        self.update(frame.snap)
