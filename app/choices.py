"""The run's own menus (controller, speed, dt, task, plot window, step size) with their choices,
and the presets: what the control panel offers besides the declared gains' sliders."""

from __future__ import annotations

import math
from collections.abc import Callable

from smc_core import (
    NUMBERS,
    PARAMETERS,
    REGISTRY,
    Parameter,
)
from smc_core.live import MODES as RUNS
from smc_core.live import Mode

SLIDERS: tuple[Parameter, ...] = tuple(NUMBERS.values())
"""One slider per numeric setting the core declares (`smc_core.parameters`), keyed by its name, in
the tab of its section; the per-joint ones also get a slider per joint in the tab's "Per joint"
folder. Label, range, step and hint come from the declaration; defaults from the dataclasses."""
TAB_TITLES = {"smc": "Controller", "observer": "Observer", "plant": "Plant"}
"""The tab of each section (one row of tabs with Presets)."""
_SWITCHING = PARAMETERS["switching"]


def _mode_label(mode: str, names: tuple[str, ...]) -> str:
    labels = [REGISTRY[name].label for name in names]
    if mode == "compare":
        return f"Compare {labels[0]} and {labels[1]}"
    if mode == "all":
        return "All three" if len(names) == 3 else f"All {len(names)}"
    return REGISTRY[names[0]].title if len(names) == 1 else " and ".join(labels)


_ORDER = ("compare", "all", *(m for m, n in RUNS.items() if len(n) == 2 and m != "compare"))
MODES: dict[str, Mode] = {
    _mode_label(mode, RUNS[mode]): mode
    for mode in (*_ORDER, *(m for m, n in RUNS.items() if len(n) == 1))
    if mode in RUNS
}
"""The Controller menu: each of the live run's modes (derived from the registry) by its words."""
COMPARE = _mode_label("compare", RUNS["compare"])
SWITCHINGS = {label: value for value, label in _SWITCHING.spec.choices}
"""The switching functions of every law, as the menu names them."""
SPEEDS = {"0.25×": 0.25, "0.5×": 0.5, "1×": 1.0, "2×": 2.0, "as fast as possible": math.inf}
TASKS = {"Cartesian path (IK)": "cartesian", "Joint sinusoids (no IK)": "joint"}
WINDOWS = {"0.1 s (every step at dt ≥ 1 ms)": 0.1, "1 s": 1.0, "5 s": 5.0, "20 s": 20.0}
STEPS = {"1 control step": None, "10 ms": 0.01, "100 ms": 0.1}
"""What Step advances: one control step, or this many seconds of simulation [s]."""
DTS = {"0.1 ms": 1e-4, "0.2 ms": 2e-4, "0.5 ms": 5e-4, "1 ms": 1e-3, "2 ms": 2e-3, "5 ms": 5e-3}


def _preset(mode: str = "compare", **values: float) -> Callable[[], dict[str, object]]:
    """A preset: control values by key ("mode", "friction", a parameter's name), defaults elsewhere."""
    unknown = set(values) - set(NUMBERS)
    if unknown:
        raise KeyError(f"preset sets unknown parameters {sorted(unknown)}")

    def build() -> dict[str, object]:
        out: dict[str, object] = {p.name: p.default for p in SLIDERS}
        out.update(
            {
                "mode": mode,
                "friction": True,
                "switching": _SWITCHING.default,
                "dt": "1 ms",
                "task": "Cartesian path (IK)",
                "speed": "1×",
                "loop": True,
                "window": "5 s",
            }
        )
        out.update(values)
        return out

    return build


PRESETS: dict[str, Callable[[], dict[str, object]]] = {
    "Letter, Table 1": _preset(),
    "No observer (SMC with ρ only)": _preset("smc", delta_bound=0.0),
    "Weak observer (π₁ = 2, π₂ = 4)": _preset("compare", pi1=2.0, pi2=4.0),
    "Huge switching gain (ρ = 30)": _preset("compare", rho=30.0),
    "Boundary layer (φ_b = 0.05)": _preset("compare", boundary_layer=0.05),
    "Triple disturbance (k_d = 3)": _preset("compare", disturbance_scale=3.0),
}
"""Presets that teach; the first is the letter's setting."""
