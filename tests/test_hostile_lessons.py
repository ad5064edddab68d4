"""Lessons that cannot stop the dashboard: a folder of hostile lesson files (tests/data/hostile_lessons,
the second reliability trial's cases, and the large ones generated here) read beside the shipped
lessons as the dashboard reads them at its start."""

from __future__ import annotations

import shutil
import tracemalloc
from pathlib import Path

import pytest

import app.lessons.files as lesson_files
from app.lessons.files import FOLDER, read_lessons

HOSTILE = Path(__file__).parent / "data" / "hostile_lessons"
HEAD = 'title = "{name}"\n[[step]]\nsay = "Watch."\nrun_until = 1.0\nview = {{ charts = ["error", "s"] }}\n'
LONG = "characters; a claim has at most 200 characters"
FORMAT = "a format's width is at most 30 and its precision at most 20"
NAMES = "only names such as usosmo.rms_error, numbers and + - * / are allowed"
REASONS = {
    "n1-deep-unary": f"claim '-------------------------…' has 3,017 {LONG}",
    "n1-sum-claim": f"claim '1+1+1+1+1+1+1+1+1+1+1+1+1…' has 4,007 {LONG}",
    "n1-huge-expect": f"claim '1+1+1+1+1+1+1+1+1+1+1+1+1…' has 190,015 {LONG}",
    "n1-sum-placeholder": "'1+1+1+1+1+1+1+1+1+1+1+1+1…' has 3,981 characters; an expression has at most 200 "
    "characters",
    "n1-deep-short": "'-------------------------smc.rms_error' nests more than 20 operators",
    "parens-5000": f"claim '(((((((((((((((((((((((((…' has 10,017 {LONG}",
    "digits-5000": f"claim 'smc.rms_error < 100000000…' has 5,016 {LONG}",
    "n2-width-huge": f"'{{smc.rms_error:>9999999999999}}': {FORMAT}",
    "n2-precision-huge": f"'{{smc.rms_error:.999999999f}}': {FORMAT}",
    "n2-precision-x40": "at most 20 placeholders in a text, got 40",
    "n2-width-20m": f"'{{smc.rms_error:>20000000}}': {FORMAT}",
    "n2-width-3000-digits": f"'{{smc.rms_error:>999999999…': {FORMAT}",
    "n3-400-digits": f"claim 'smc.rms_error < 100000000…' has 417 {LONG}",
    "n3-infinite": "'1e999' is not a finite number (a float holds at most about 1.8·10³⁰⁸)",
    "many-claims": "at most 10 claims, got 9,000",
    "code-import": f"\"__import__('os').system('touch pwned')\": {NAMES}",
    "code-power": f"'10**10**10': {NAMES}",
    "code-dunder": "'smc.rms_error.__class__': smc.rms_error.__class__ is not <controller>.<metric> "
    "(controllers smc, usosmo, sta, ctc; metrics rms_error, torque_tv, observer_rms, switch_rate, "
    "max_abs_s, reach_time, chatter, chatter_hz, torque_chatter)",
    "conversion": "'smc.rms_error!r' is not an expression",
    "spec-string": "'{smc.rms_error:s}': 's' is not a number format",
}
"""Each hostile file, and what its refusal says after `<file>, step 1: `."""


def hostile_folder(folder: Path) -> Path:
    """The shipped lessons, the committed hostile files, and the large hostile files (written here,
    up to the 200 kB a lesson file may have, rather than committed)."""
    for path in [*FOLDER.glob("*.toml"), *HOSTILE.glob("*.toml")]:
        shutil.copy(path, folder / path.name)
    large = {
        "n1-huge-expect": "+".join(["1"] * 95_000) + " < smc.rms_error",  # N1: a 190 kB claim
        "parens-5000": "(" * 5000 + "smc.rms_error" + ")" * 5000 + " < 1",
        "digits-5000": "smc.rms_error < 1" + "0" * 4999,
    }
    for name, claim in large.items():
        (folder / f"{name}.toml").write_text(HEAD.format(name=name) + f'expect = ["{claim}"]\n')
    claims = ", ".join(['"smc.rms_error < 1"'] * 9000)
    (folder / "many-claims.toml").write_text(HEAD.format(name="many-claims") + f"expect = [{claims}]\n")
    assert all(p.stat().st_size <= lesson_files.MAX_LESSON_BYTES for p in folder.iterdir())
    return folder


def test_every_hostile_lesson_is_listed_with_its_reason_and_every_real_one_loads(tmp_path):
    """Read as the dashboard starts, each hostile file is listed as not loaded with a one-line reason
    naming it, its step and the bound it breaks, every shipped lesson still loads, and no refusal
    allocates what the file asks for (a format is read, never run: the whole read peaks at a few MB)."""
    folder = hostile_folder(tmp_path)
    tracemalloc.start()
    try:
        lessons, problems = read_lessons(folder)
        peak = tracemalloc.get_traced_memory()[1]  # [bytes]
    finally:
        tracemalloc.stop()
    shipped, none = read_lessons(FOLDER)
    assert none == []
    assert [lesson.title for lesson in lessons] == [lesson.title for lesson in shipped]
    assert len(problems) == len(REASONS) == len(list(HOSTILE.glob("*.toml"))) + 4
    for problem in problems:
        name = problem.split(".toml", 1)[0]
        assert problem == f"{name}.toml, step 1: {REASONS[name]}"
    assert peak < 16_000_000  # (the 20 MB card's format alone took 20 MB)


def test_any_failure_of_one_lesson_lists_it_and_the_others_load(tmp_path, monkeypatch):
    """A failure read_lesson does not foresee (here a RuntimeError in one lesson's check) lists that
    lesson as not loaded, in one line with the error's type, and the other lessons load."""
    for path in FOLDER.glob("*.toml"):
        shutil.copy(path, tmp_path / path.name)
    check = lesson_files._check_shown

    def fails_on_lesson_3(lesson):
        if lesson.path.name.startswith("3-"):
            raise RuntimeError("an unforeseen failure\nover two lines")
        check(lesson)

    monkeypatch.setattr(lesson_files, "_check_shown", fails_on_lesson_3)
    lessons, problems = read_lessons(tmp_path)
    assert len(lessons) == len(list(FOLDER.glob("*.toml"))) - 1
    assert problems == [
        "3-observer.toml: cannot be read (RuntimeError: an unforeseen failure over two lines)"
    ]


@pytest.mark.parametrize("error", [RecursionError, MemoryError])
def test_running_out_of_stack_or_memory_in_one_lesson_lists_it(tmp_path, monkeypatch, error):
    """A RecursionError or a MemoryError while reading one lesson lists it as too large or nested too
    deep to read; the dashboard still starts."""
    shutil.copy(FOLDER / "1-smc-chatter.toml", tmp_path)

    def runs_out(lesson):
        raise error()

    monkeypatch.setattr(lesson_files, "_check_shown", runs_out)
    assert read_lessons(tmp_path) == (
        [],
        ["1-smc-chatter.toml: cannot be read (nested too deep or too large to read)"],
    )
