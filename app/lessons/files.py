"""Lesson files (app/lessons/*.toml): their format, and reading and checking them (`read_lessons`).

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
(app/lessons/claims.py has the syntax), and `say` may quote the run's numbers as placeholders such as
`{smc.reach_time:.2f}`, filled in when the run pauses. Both need `run_until`. The page lists the
claims under the text with their measured values; tests/test_lesson_claims.py runs every step of
every shipped lesson headless and fails, naming the lesson, the step and the value, on a claim
that its run does not bear out.

`settings` takes the keys of a preset (app/controls/choices.py), each with a value, never a menu's words:
every gain's name ("beta", "pi2", "disturbance_scale", "actuator_lag", ...), each menu's (with its
value: "switching" sign, tanh or fraction, "velocity" exact, difference or filtered),
and the run's own settings, declared in `smc_core.run_settings` with the values each takes:
"mode" ("compare", "smc", ...), "dt" [s] (0.001), "task" ("cartesian" or "joint"), "speed",
"window" [s], "loop" and "friction" (true or false). Starting a lesson puts the letter's settings back first;
each step then changes only what it names. A file that does not parse, or names an unknown key, is
listed in the tab with the reason; the other lessons load. So is any file that cannot be used,
whatever it holds: a claim or a placeholder over the bounds of app/lessons/claims.py (length, nesting,
numbers, formats), more than MAX_CLAIMS claims in a step, or a failure no check foresaw (listed as
"cannot be read", in one line of at most MAX_PROBLEM characters). So is one with a step that quotes a
run's number on the Live plots without a chart that draws it among the first two it names, the two
that stand beside the step's card on a projected page (`ON_PAGE`; `claims.DRAWN_IN` says which
charts draw which metric).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

from smc_core import NUMBERS, ConfigError, robots
from smc_core.run_settings import RUN_SETTINGS, SHOWN
from smc_core.user_files import read_text

from ..charts.styles import CHARTS, PlotView
from ..controls.choices import MENU_WORDS
from .claims import DRAWN_IN, PLACEHOLDER, Claim, ClaimError, metric_of, placeholders

log = logging.getLogger(__name__)

MAX_LESSON_BYTES = 200_000
"""Largest lesson file read (the shipped ones are 2-4 kB)."""
MAX_TITLE = 120
"""Longest lesson title [characters]: titles are the Lesson menu's options, sent to every page (a
20 MB title closed the socket of the page that picked it)."""
MAX_TEXT = 4000
"""Longest text of a step or of `shows` [characters]."""
FOLDER = Path(__file__).parent
"""Where the lessons ship (one file per lesson, read in name order)."""
MAX_CLAIMS = 10
"""Most claims of one step (the shipped lessons make at most three): the card lists those that fail."""
MAX_PROBLEM = 300
"""Longest line that lists a lesson not loaded [characters]: the lines are sent to every page."""
STEP_KEYS = {"say", "equation", "settings", "run_until", "robot", "expect", "view"}
ON_PAGE = 2
"""The charts that stand beside a step's card on a 1280 × 720 page (`charts.ASPECTS`): its first two,
in the order the step names them (the panel draws them in that order)."""
TABS = ("Live plots", "Phase plane", "Landscape")
"""The plot panel's tabs a step's view may open (the step's card stands at the top of each)."""
DEFAULT_SCALE = "symlog, 1 µrad to 0.3 rad"
"""The phase plane's scale when a step names none (its menu's first entry)."""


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
    """One lesson file; LessonError naming the file and the problem, whatever the file holds (a
    failure no check foresaw too: the file "cannot be read", and the log has its traceback)."""
    try:
        return _read_lesson(path)
    except LessonError:
        raise
    except (RecursionError, MemoryError):
        raise LessonError(f"{path.name}: cannot be read (nested too deep or too large to read)") from None
    except Exception as exc:  # (a bug or an unforeseen input: this lesson is not loaded, the others are)
        log.exception("lesson %s: unforeseen failure", path.name)
        raise LessonError(f"{path.name}: cannot be read ({type(exc).__name__}: {exc})") from None


def _read_lesson(path: Path) -> Lesson:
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
    lesson = Lesson(title.strip(), shows.strip(), tuple(_step(path, i, s) for i, s in enumerate(steps)), path)
    _check_shown(lesson)
    return lesson


def shown_view(lesson: Lesson, index: int) -> dict[str, Any]:
    """What the page shows at step `index`: each step's view from a plain one, so that Previous
    gives what that step showed, with the tab only where this step names it (a page may have opened
    another since)."""
    view: dict[str, Any] = {"joint": 0, "hold": False, "phase_joint": 1, "phase_scale": DEFAULT_SCALE}
    view["charts"] = list(PlotView().charts)
    for earlier in lesson.steps[: index + 1]:
        view.update({k: v for k, v in earlier.view.items() if k != "tab"})
    view.update({k: v for k, v in lesson.steps[index].view.items() if k == "tab"})
    return view


def _check_shown(lesson: Lesson) -> None:
    """LessonError unless every step that quotes its run's numbers in the Live plots shows a chart
    that draws each metric it quotes among its first ON_PAGE: a number on the card has its picture
    beside it, on the page."""
    for index, step in enumerate(lesson.steps):
        view = shown_view(lesson, index)
        # A step that names no tab is checked as on the Live plots: it leaves the tab the page shows,
        # which after a Previous may be the Live plots even where the lesson had opened another.
        if view.get("tab", TABS[0]) != TABS[0]:
            continue
        charts = view["charts"]
        for expression in placeholders(step.say):
            for name in expression.names:
                drawn = DRAWN_IN.get(metric_of(name), ())
                if drawn and not set(drawn) & set(charts[:ON_PAGE]):
                    raise LessonError(
                        f"{lesson.path.name}, step {index + 1}: quotes {name}, but none of the charts "
                        f"that draw it ({' or '.join(drawn)}) is among its first {ON_PAGE} (it shows "
                        f"{', '.join(charts)}: view = {{ charts = [...] }})"
                    )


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
    if len(expect) > MAX_CLAIMS:
        raise LessonError(f"{where}: at most {MAX_CLAIMS} claims, got {len(expect):,}")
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
    from ..charts.phase import SCALES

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
            problem = " ".join(str(exc).split())  # (one line, whatever the file's text held)
            if len(problem) > MAX_PROBLEM:
                problem = problem[: MAX_PROBLEM - 1] + "…"
            log.warning("lesson skipped: %s", problem)
            problems.append(problem)
    return lessons, problems
