"""Lessons that cannot lie: every step of every shipped lesson is applied as the page applies it, run
to its pause headless, and each claim it makes is checked against that run's readouts."""

from __future__ import annotations

import dataclasses
import math
import re

import pytest
from waiting import wait_for

from app.lessons.claims import Claim, ClaimError, fill, measure, placeholders
from app.lessons.files import LessonError, read_lesson, read_lessons
from smc_core.live import Apply, LiveRun, Pause, Play, Reset


class Runs:
    """One fast headless LiveRun per arm: a step's settings at full speed, to its pause."""

    def __init__(self) -> None:
        self._runs: dict[str, LiveRun] = {}

    def pause_at(self, key: str, model, settings, until: float):
        run = self._runs.get(key)
        if run is None:
            run = self._runs[key] = LiveRun(settings, model.copy(), playing=False).start()
        run.submit(Pause())
        run.submit(Apply(dataclasses.replace(settings, speed=math.inf)))
        run.submit(Reset())
        run.submit(Play(until=until))
        dt = settings.config.dt
        return wait_for(
            lambda: (
                (s := run.snapshot()) is not None
                and s.status == "paused"
                and abs(s.t_end - until) <= 1.5 * dt
                and s.settings.config == settings.config
                and all(r.metrics for r in s.runs)
                and s
            ),
            120.0,
            f"the run paused at {until} s",
        )

    def close(self) -> None:
        for run in self._runs.values():
            run.stop()


@pytest.mark.docs_numbers
def test_every_claim_of_every_lesson_holds_on_its_own_run(dash):
    """Each step's settings, as Start/Next apply them, run to the step's pause; every `expect` claim
    holds on those readouts and every placeholder of its text has a value. A failure names the
    lesson, the step, the claim and the measured values."""
    runs = Runs()
    failures, checked = [], 0
    try:
        for lesson in dash.view.lessons.lessons:
            for i, step in enumerate(lesson.steps):
                assert dash.view.lessons.go(lesson, i), (lesson.title, i + 1)
                if not step.checked():
                    continue
                settings = dash.view.controls.applied
                snap = runs.pause_at(dash.view.robot.value, dash.view.current_model, settings, step.run_until)
                values = measure(snap)
                for claim in step.expect:
                    checked += 1
                    holds, a, b = claim.check(values)
                    if not holds:
                        failures.append(
                            f"{lesson.path.name} step {i + 1}: {claim.text} (measured {a:.4g} vs {b:.4g})"
                        )
                text = fill(step.say, values)
                if text.count("–") > step.say.count("–"):  # fill() writes – for a name not measured
                    failures.append(f"{lesson.path.name} step {i + 1}: a placeholder has no value: {text}")
                if re.search(r"\d[eE][+-]?\d", text):  # (a class reads 1.52·10⁵, not 1.52e+05)
                    failures.append(f"{lesson.path.name} step {i + 1}: a number in e-notation: {text}")
    finally:
        runs.close()
        dash.live.submit(Pause())
        dash.view.robot.value = "arm3"
    assert not failures, "\n".join(failures)
    assert checked >= 20  # the lessons claim what they show


def test_a_false_claim_fails_and_names_its_value():
    """A claim the run contradicts is False, with the value measured; a name the run lacks is a
    KeyError; a malformed claim is refused when the file is read."""
    values = {"smc.rms_error": 3e-4, "usosmo.rms_error": 2e-6, "usosmo.reach_time": math.inf}
    holds, a, b = Claim.parse("usosmo.rms_error > 1e-3").check(values)
    assert not holds and a == 2e-6 and b == 1e-3
    assert Claim.parse("smc.rms_error / usosmo.rms_error > 100").check(values)[0]
    assert not Claim.parse("usosmo.reach_time < 0.5").check(values)[0]  # "not yet" is later than any time
    with pytest.raises(KeyError):
        Claim.parse("sta.rms_error < 1").check(values)
    for bad in (
        "smc.rms_error",
        "smc.rms_error < 1 < 2",
        "__import__('os') < 1",
        "smc.rmse < 1",
        "pid.rms_error < 1",
    ):
        with pytest.raises(ClaimError):
            Claim.parse(bad)
    with pytest.raises(ClaimError):
        placeholders("error {smc.rms_error:.2q}")
    assert fill("{usosmo.rms_error:.1e} rad, {usosmo.reach_time}", values) == "2.0·10⁻⁶ rad, not yet"
    assert fill("{usosmo.rms_error:.1e} rad", None) == "… rad"


def test_measure_reads_the_tables_worst_joint_and_each_joint(paused):
    """measure() gives the worst joint under the metric's name (as the Live metrics table shows it)
    and each joint under name[j]; a joint that has not reached reads as not yet (inf)."""
    from smc_core.live import Step

    paused.submit(Step(300))
    snap = wait_for(
        lambda: (s := paused.snapshot()).runs and s.runs[0].state.step == 300 and s.runs[0].metrics and s
    )
    values = measure(snap)
    run = snap.runs[0]
    assert values[f"{run.name}.rms_error"] == max(run.metrics["rms_error_joint"])
    assert values[f"{run.name}.rms_error[2]"] == run.metrics["rms_error_joint"][1]
    reach = run.metrics["reach_time"]
    assert values[f"{run.name}.reach_time"] == (math.inf if None in reach else max(reach))


def test_a_claim_or_a_quoted_number_needs_a_run_to_pause(tmp_path):
    """A step that claims or quotes its run's numbers without run_until is refused when read."""
    path = tmp_path / "x.toml"
    path.write_text('title = "T"\n[[step]]\nsay = "its error is {smc.rms_error}"\n')
    with pytest.raises(LessonError, match="needs run_until"):
        read_lesson(path)
    path.write_text('title = "T"\n[[step]]\nsay = "s"\nrun_until = 1.0\nexpect = ["smc.rms_error <"]\n')
    with pytest.raises(LessonError, match="step 1: claim"):
        read_lesson(path)


def test_every_step_that_changes_the_controller_runs_or_says_press_play():
    """A step that switches the controller or the arm either runs to a pause or tells the class to
    press Play (else the run sits paused at t = 0 and the step shows nothing)."""
    lessons, problems = read_lessons()
    assert problems == []
    for lesson in lessons:
        for i, step in enumerate(lesson.steps):
            changes = "mode" in step.settings or step.robot is not None
            if changes and step.run_until is None:
                assert "press Play" in step.say, (lesson.title, i + 1)


def test_every_parse_of_a_claim_holds_the_lock_that_keeps_threads_apart(monkeypatch):
    """In CPython 3.11 two threads in ast.parse at once can fail with SystemError "AST constructor
    recursion depth mismatch" (python/cpython#106905): the sandbox's benchmark lost a page's view to
    it, as twenty pages built their views (and read the lessons) at once. Each parse of a claim and
    of its two sides holds app.lessons.claims' lock."""
    import ast

    import app.lessons.claims as claims

    held: list[bool] = []
    parse = ast.parse

    def spy(*args, **kwargs):
        held.append(claims._PARSING.locked())
        return parse(*args, **kwargs)

    monkeypatch.setattr(claims.ast, "parse", spy)
    claims.Claim.parse("smc.torque_tv / usosmo.torque_tv > 50")
    assert len(held) == 3 and all(held)


def test_a_claim_or_placeholder_is_bounded_in_length_and_depth():
    """A claim or a placeholder's expression of up to 200 characters and 20 nested operators parses;
    a longer or deeper one is a ClaimError naming the bound, never a RecursionError."""
    Claim.parse("smc.rms_error < 1." + "0" * 182)  # 200 characters
    Claim.parse("-" * 20 + "smc.rms_error < 1")
    Claim.parse(" + ".join(["smc.rms_error"] * 10) + " < 1")
    placeholders("{" + "-" * 20 + "smc.rms_error}")
    with pytest.raises(ClaimError, match="has 201 characters; a claim has at most 200 characters"):
        Claim.parse("smc.rms_error < 1." + "0" * 183)
    with pytest.raises(ClaimError, match="nests more than 20 operators"):
        Claim.parse("-" * 21 + "smc.rms_error < 1")
    with pytest.raises(ClaimError, match="nests more than 20 operators"):
        placeholders("{" + "+".join(["1"] * 22) + "}")
    for deep in ("-" * 3000 + "smc.rms_error < 1", "+".join(["1"] * 2000) + " < smc.rms_error"):
        with pytest.raises(ClaimError, match="a claim has at most 200 characters"):
            Claim.parse(deep)
    with pytest.raises(ClaimError, match="an expression has at most 200 characters"):
        placeholders("{" + "+".join(["1"] * 1991) + "}")


def test_a_number_no_float_holds_is_refused_when_read():
    """A literal that is not a finite float (1e999; a 401-digit integer, too long for a claim anyway)
    is refused when the lesson is read, not at the step's pause."""
    with pytest.raises(ClaimError, match="has 417 characters"):
        Claim.parse("smc.rms_error < 1" + "0" * 400)
    with pytest.raises(ClaimError, match=r"^'1e999' is not a finite number"):
        Claim.parse("smc.rms_error < 1e999")
    with pytest.raises(ClaimError, match=r"^'1e999' is not a finite number"):
        placeholders("{-1e999 + smc.rms_error}")
    assert Claim.parse("smc.rms_error < 1" + "0" * 180).check({"smc.rms_error": 1.0})[0]
    assert Claim.parse("smc.rms_error < 1e308").check({"smc.rms_error": 1.0})[0]


def test_a_format_is_read_against_the_mini_language_and_bounded():
    """A placeholder's format is checked by reading it as Python's format mini-language, never by
    running it: a width up to 30 and a precision up to 20 pass, a larger one or anything else is
    refused."""
    for spec in (".2f", ".3g", "+.2e", "*^30.20g", ",.1f", "_.0f", ">30", "010.3f", "#.3g", ".1%", " .2E"):
        placeholders(f"{{smc.rms_error:{spec}}}")
    for spec in (">31", ".21f", ">9999999999999", ".999999999f", "0" + "9" * 3000):
        with pytest.raises(ClaimError, match="a format's width is at most 30 and its precision at most 20"):
            placeholders(f"{{smc.rms_error:{spec}}}")
    for spec in (".2d", "s", ".2q", "\n>5", ">>>5", ".f"):
        with pytest.raises(ClaimError, match="is not a number format"):
            placeholders(f"{{smc.rms_error:{spec}}}")
    with pytest.raises(ClaimError, match="at most 20 placeholders in a text, got 21"):
        placeholders(" ".join(["{smc.rms_error}"] * 21))


def test_a_filled_number_is_at_most_max_filled_characters():
    """A format within the bounds can still write 10³⁰⁰ with 20 decimals (321 characters): such a
    placeholder reads in the default format instead, so that each fills at most MAX_FILLED."""
    from app.lessons import claims

    assert fill("{smc.rms_error:.20f}", {"smc.rms_error": 0.5}) == "0.50000000000000000000"
    assert fill("{smc.rms_error:.20f}", {"smc.rms_error": 1e300}) == "1·10³⁰⁰"
    assert len(fill("{-smc.rms_error:>30.20f}", {"smc.rms_error": 1e20})) <= claims.MAX_FILLED


def test_an_arithmetic_failure_at_the_pause_is_a_failed_claim():
    """At the step's pause, a side whose arithmetic fails other than by a division by zero (a value no
    float holds) makes its claim fail, with nan as its value, and its placeholder reads –, instead of
    raising (the card stayed at "…")."""
    values = {"smc.rms_error": 10**400, "usosmo.rms_error": 2.0}
    holds, a, b = Claim.parse("smc.rms_error / usosmo.rms_error > 1").check(values)
    assert not holds and math.isnan(a) and b == 1.0
    assert fill("error {smc.rms_error / 2:.2g} rad", values) == "error – rad"
    with pytest.raises(ZeroDivisionError):  # (the page shows it as not measured, as before)
        Claim.parse("usosmo.rms_error / 0 > 1").check(values)


def test_every_shipped_claim_reads_in_words_beside_its_syntax():
    """Each claim of every lesson reads as words with its value in its unit ("the SMC's reaching
    time above 4 s: not reached yet"), no metric's code name left in them (V19: the list read
    "smc.reach_time > 4 (smc.reach_time = inf)")."""
    import re

    from app.lessons.claim_words import in_words
    from app.lessons.files import read_lessons

    lessons, _ = read_lessons()
    claims = [c for lesson in lessons for step in lesson.steps for c in step.expect]
    assert claims
    for claim in claims:
        words = in_words(claim, 2.5e-6)
        assert not re.search(r"[a-z_]+\.[a-z_]+", words), words
        assert words.endswith(("rad", "N m/s", "Hz", "rad/s", "N m", "rad/s²", "1/s", " s", ": 2.5·10⁻⁶")), (
            words
        )
    reach = Claim.parse("smc.reach_time > 4")
    assert in_words(reach, float("inf")) == "SMC's reaching time above 4 s: not reached yet"
