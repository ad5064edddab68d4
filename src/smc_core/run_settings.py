"""A run's own settings (what is not a gain): each declared once, with its label, unit, choices and default.

    mode      which controllers run side by side ("compare", "smc", "all", ...)
    dt        the control period [s]               duration  the run's length [s]
    speed     simulated seconds per wall second    window    the seconds the plots show [s]
    task      "cartesian" (the letter's path, IK) or "joint" (sinusoids per joint)
    loop      start over at the end                friction  whether the friction f_r acts

The gains are declared on their dataclasses (`smc_core.param`); these are declared here, and the
dashboard's menus and checkboxes, the command-line flags' help, the presets and the lessons derive
from `RUN_SETTINGS`. Presets and lessons name values (`dt = 0.001`, `task = "joint"`), never a
menu's words: a menu shows a value by its words ("1 ms") and reads it back (`RunSetting.words`,
`RunSetting.value`). `run_values` and `with_run_values` carry the values between a LiveSettings
and a plain dict.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from .controllers import REGISTRY
from .errors import ConfigError
from .ik import DEFAULT_SEED
from .live.commands import MODES, LiveSettings
from .plant import PlantSettings
from .simulation import SimConfig
from .trajectory import CartesianTask, JointTask


@dataclass(frozen=True)
class RunSetting:
    """One of a run's own settings as people see it."""

    name: str
    """Its key in presets, lessons and the controls ("dt")."""
    label: str
    """The control's label ("dt (control period)")."""
    unit: str
    """Its unit ("s"), empty when it has none."""
    help: str
    """One line: what it is (a tooltip, a flag's help)."""
    default: Any
    """Its default value (the letter's, from the dataclasses where they hold it)."""
    choices: tuple[tuple[Any, str], ...] = ()
    """(value, the menu's words) pairs; empty for a checkbox (a bool) or a number no menu offers."""
    shown: bool = True
    """Whether the dashboard has a control for it (`duration` is a file's or a flag's only)."""

    @property
    def hint(self) -> str:
        """The help with the unit, for a tooltip."""
        return f"{self.help} [{self.unit}]" if self.unit else self.help

    @property
    def kind(self) -> type:
        """What its values are: bool, float or str."""
        return (
            type(self.default)
            if not isinstance(self.default, int) or isinstance(self.default, bool)
            else float
        )

    def words(self, value: Any) -> str:
        """How the menu names `value` ("1 ms" for 0.001); ConfigError if the menu has no such value."""
        for v, w in self.choices:
            if _same(v, value):
                return w
        raise ConfigError(f"{self.name} must be one of {self.values_text}, got {value!r}")

    def value(self, words: str) -> Any:
        """The value the menu's `words` stand for; ConfigError for words the menu lacks."""
        for v, w in self.choices:
            if w == words:
                return v
        raise ConfigError(f"{self.name}: no menu entry {words!r}")

    @property
    def values_text(self) -> str:
        """The values it takes, for an error message ("0.0001, 0.0002, ...")."""
        return ", ".join(_text(v) for v, _ in self.choices)

    def check(self, value: Any) -> Any:
        """`value` if it is one this setting takes (a choice's value, a bool, a number > 0), as the
        setting holds it; ConfigError naming the setting otherwise."""
        if self.choices:
            for v, _ in self.choices:
                if type(value) is not bool and _same(v, value):
                    return v
            raise ConfigError(f"{self.name} must be one of {self.values_text}, got {value!r}")
        if self.kind is bool:
            if not isinstance(value, bool):
                raise ConfigError(f"{self.name} must be true or false, got {value!r}")
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
            raise ConfigError(f"{self.name} must be a number > 0 [{self.unit}], got {value!r}")
        return float(value)


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, (int, float)) and not isinstance(b, bool):
        return a == b or math.isclose(a, b, rel_tol=1e-9)
    return bool(type(a) is type(b) and a == b)


def _text(value: Any) -> str:
    return (
        f'"{value}"' if isinstance(value, str) else f"{value:g}" if isinstance(value, float) else str(value)
    )


def mode_words(mode: str) -> str:
    """How the Controller menu names a mode, from the registry's labels ("Compare SMC and USOSMO")."""
    names = MODES[mode]
    labels = [REGISTRY[name].label for name in names]
    if mode == "compare":
        return f"Compare {labels[0]} and {labels[1]}"
    if mode == "all":
        words = {2: "two", 3: "three", 4: "four", 5: "five", 6: "six"}
        return f"All {words.get(len(names), len(names))}"
    return REGISTRY[names[0]].title if len(names) == 1 else " and ".join(labels)


def _mode_order() -> tuple[str, ...]:
    pairs = [m for m, n in MODES.items() if len(n) == 2 and m != "compare"]
    singles = [m for m, n in MODES.items() if len(n) == 1]
    return tuple(m for m in ("compare", "all", *pairs, *singles) if m in MODES)


_SIM, _LIVE = SimConfig(), LiveSettings()
RUN_SETTINGS: dict[str, RunSetting] = {
    s.name: s
    for s in (
        RunSetting(
            "mode", "Controller", "", "which controllers run, side by side from the same start",
            _LIVE.mode, tuple((m, mode_words(m)) for m in _mode_order()),
        ),
        RunSetting(
            "speed", "Speed", "", "simulated seconds per wall second", _LIVE.speed,
            ((0.25, "0.25×"), (0.5, "0.5×"), (1.0, "1×"), (2.0, "2×"), (math.inf, "as fast as possible")),
        ),
        RunSetting(
            "dt", "dt (control period)", "s", "control period", _SIM.dt,
            ((1e-4, "0.1 ms"), (2e-4, "0.2 ms"), (5e-4, "0.5 ms"), (1e-3, "1 ms"), (2e-3, "2 ms"),
             (5e-3, "5 ms")),
        ),
        RunSetting("duration", "Duration", "s", "run length", _SIM.duration, shown=False),
        RunSetting(
            "task", "Task", "", "the letter's path, or sinusoids per joint", "cartesian",
            (("cartesian", "Cartesian path (IK)"), ("joint", "Joint sinusoids (no IK)")),
        ),
        RunSetting(
            "loop", f"Loop the {_SIM.duration:g} s task", "", "start over when the run reaches its end",
            _LIVE.loop,
        ),
        RunSetting(
            "window", "Plot window", "s",
            "how many seconds the plots show; longer windows draw each bucket's min and max",
            _LIVE.plot_window,
            ((0.1, "0.1 s (every step at dt ≥ 1 ms)"), (1.0, "1 s"), (5.0, "5 s"), (20.0, "20 s")),
        ),
        RunSetting(
            "friction", "Friction f_r", "", "the friction f_r = f_c sign(φ̇) + f_v φ̇ [N m] on the true plant",
            PlantSettings().friction,
        ),
    )
}  # fmt: skip
"""The run's own settings by name, in the order the control panel shows them."""

SHOWN = tuple(name for name, s in RUN_SETTINGS.items() if s.shown)
"""The ones the dashboard has a control for (presets and lessons set these)."""


def defaults() -> dict[str, Any]:
    """The default value of each shown run setting."""
    return {name: RUN_SETTINGS[name].default for name in SHOWN}


def run_values(settings: LiveSettings) -> dict[str, Any]:
    """The shown run settings' values in `settings` ({"mode": "compare", "dt": 0.001, ...})."""
    config = settings.config
    return {
        "mode": settings.mode,
        "speed": settings.speed,
        "dt": config.dt,
        "task": "joint" if isinstance(config.task, JointTask) else "cartesian",
        "loop": settings.loop,
        "window": settings.plot_window,
        "friction": config.plant.friction,
    }


def with_run_values(
    base: SimConfig, values: dict[str, Any], path: CartesianTask | None = None
) -> LiveSettings:
    """LiveSettings over `base` with the shown run settings' `values` (each checked, `check`).

    `task`: "joint" keeps `base`'s joint task or makes sinusoids about its posture; "cartesian"
    keeps `base`'s path, else takes `path` (the arm's). ConfigError for a bad value."""
    v = {name: RUN_SETTINGS[name].check(values[name]) for name in SHOWN}
    task: CartesianTask | JointTask
    if v["task"] == "joint":
        posture = base.posture if base.posture is not None else DEFAULT_SEED
        task = base.task if isinstance(base.task, JointTask) else JointTask(center=tuple(posture))
    elif isinstance(base.task, CartesianTask) or path is None:
        task = base.task if isinstance(base.task, CartesianTask) else CartesianTask()
    else:
        task = path
    config = dataclasses.replace(
        base,
        controller=MODES[v["mode"]][
            -1
        ],  # (each run sets its own; one value, so equal settings compare equal)
        task=task,
        dt=v["dt"],
        plant=dataclasses.replace(base.plant, friction=v["friction"]),
    )
    return LiveSettings(
        mode=v["mode"], config=config, speed=v["speed"], loop=v["loop"], plot_window=v["window"]
    )
