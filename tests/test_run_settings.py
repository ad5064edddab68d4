"""The run's own settings are declared once (smc_core.run_settings); the controls, the flags, the
presets and the lessons derive from the declarations and name values, not a menu's words."""

from __future__ import annotations

import math

import pytest

from app.controls.choices import PRESETS
from app.lessons.files import read_lessons
from smc_core import ConfigError, JointTask, SimConfig
from smc_core.arguments import parser
from smc_core.live import LiveSettings
from smc_core.plant import PlantSettings
from smc_core.run_settings import RUN_SETTINGS, SHOWN, defaults, run_values, with_run_values


def test_the_defaults_are_the_dataclasses_and_each_is_a_menu_entry():
    sim, live = SimConfig(), LiveSettings()
    assert RUN_SETTINGS["dt"].default == sim.dt and RUN_SETTINGS["duration"].default == sim.duration
    assert RUN_SETTINGS["friction"].default == PlantSettings().friction
    assert (RUN_SETTINGS["speed"].default, RUN_SETTINGS["window"].default) == (live.speed, live.plot_window)
    assert run_values(live) == defaults()
    for s in RUN_SETTINGS.values():
        if s.choices:  # every value reads back from its words, and the default is one of them
            assert all(s.value(s.words(v)) == v for v, _ in s.choices) and s.words(s.default)


def test_values_and_settings_round_trip():
    """What the controls read (run_values) rebuilds the same LiveSettings (with_run_values)."""
    base = SimConfig()
    values = defaults() | {"dt": 5e-4, "task": "joint", "speed": math.inf, "loop": False, "friction": False}
    live = with_run_values(base, values)
    assert run_values(live) == values
    assert isinstance(live.config.task, JointTask) and not live.config.plant.friction
    assert with_run_values(base, run_values(live)) == live


@pytest.mark.parametrize(
    ("name", "value", "message"),
    [
        ("dt", "1 ms", r"dt must be one of 0\.0001, .*0\.005, got '1 ms'"),
        ("dt", 0.0003, r"dt must be one of"),
        ("task", "Cartesian path (IK)", r'task must be one of "cartesian", "joint"'),
        ("loop", 1, r"loop must be true or false"),
        ("speed", True, r"speed must be one of"),
    ],
)
def test_a_menu_word_or_an_unoffered_value_is_refused_by_name(name, value, message):
    with pytest.raises(ConfigError, match=message):
        with_run_values(SimConfig(), defaults() | {name: value})


def test_presets_hold_values_the_declarations_take():
    for title, build in PRESETS.items():
        values = build()
        assert set(SHOWN) <= set(values), title
        with_run_values(SimConfig(), values)  # raises on a menu word or an unoffered value


def test_the_flags_help_and_defaults_come_from_the_declarations(capsys):
    args = parser().parse_args(["run", "--task", "joint"])
    assert (args.task, args.dt, args.duration) == ("joint", SimConfig().dt, SimConfig().duration)
    with pytest.raises(SystemExit):
        parser().parse_args(["run", "--help"])
    shown = " ".join(capsys.readouterr().out.split())
    for name in ("dt", "duration", "task"):
        assert RUN_SETTINGS[name].help in shown, name


def test_a_lesson_names_values_and_a_menu_word_is_listed_with_the_values(tmp_path):
    (tmp_path / "a.toml").write_text(
        'title = "A"\n[[step]]\nsay = "s"\nsettings = { dt = 0.0005, task = "joint" }\n'
    )
    (tmp_path / "b.toml").write_text('title = "B"\n[[step]]\nsay = "s"\nsettings = { dt = "1 ms" }\n')
    lessons, problems = read_lessons(tmp_path)
    assert [lesson.steps[0].settings for lesson in lessons] == [{"dt": 0.0005, "task": "joint"}]
    assert len(problems) == 1 and "b.toml, step 1: dt must be one of 0.0001" in problems[0]


def test_the_controls_load_a_lesson_s_values_and_show_the_menu_s_words(dash):
    controls = dash.view.controls
    try:
        assert controls.load(controls.values() | {"dt": 2e-3, "window": 1.0, "task": "joint"})
        assert (controls.dt.value, controls.window.value) == ("2 ms", "1 s")
        assert controls.applied.config.dt == 2e-3 and isinstance(controls.applied.config.task, JointTask)
        assert not controls.load(controls.values() | {"dt": "2 ms"})  # words are not a value
        assert controls.applied.config.dt == 2e-3 and controls.dt.value == "2 ms"  # nothing changed
    finally:
        assert controls.load(PRESETS["Letter, Table 1"]())
    assert controls.applied.config.dt == SimConfig().dt
