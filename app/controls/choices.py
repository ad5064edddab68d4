"""What the control panel offers besides the run's own settings (`smc_core.run_settings`): the
declared gains' sliders and tabs, the switching functions, and the presets."""

from __future__ import annotations

from collections.abc import Callable

from smc_core import NUMBERS, PARAMETERS, Parameter
from smc_core.run_settings import RUN_SETTINGS, SHOWN, defaults

SLIDERS: tuple[Parameter, ...] = tuple(NUMBERS.values())
"""One slider per numeric setting the core declares (`smc_core.parameters`), keyed by its name, in
the tab of its section; the per-joint ones also get a slider per joint in the tab's "Per joint"
folder. Label, range, step and hint come from the declaration; defaults from the dataclasses."""
TAB_TITLES = {"smc": "Controller", "observer": "Observer", "plant": "Plant"}
"""The tab of each section (one row of tabs with Lessons)."""
FOLDERS = {"arm": ("plant", "Real arm: motor, delay, sensors")}
"""The sections drawn as a folder in another's tab: (that tab's section, the folder's title)."""
MENUS: tuple[Parameter, ...] = tuple(p for p in PARAMETERS.values() if p.spec.choices)
"""One menu per choice the core declares (the switching function, the measured velocity), in the
tab of its section."""
MENU_WORDS: dict[str, dict[str, str]] = {p.name: {words: v for v, words in p.spec.choices} for p in MENUS}
"""Each menu's entries: the words it shows, and the value each stands for."""


MODES: dict[str, str] = {words: mode for mode, words in RUN_SETTINGS["mode"].choices}
"""The Controller menu: each of the live run's modes (derived from the registry) by its words."""
SWITCHINGS = MENU_WORDS["switching"]
"""The switching functions of every law, as the menu names them."""


def _preset(mode: str = "compare", **values: float) -> Callable[[], dict[str, object]]:
    """A preset: values by name (a run setting's or a gain's), the defaults elsewhere."""
    unknown = set(values) - set(NUMBERS) - set(SHOWN)
    if unknown:
        raise KeyError(f"preset sets unknown parameters {sorted(unknown)}")

    def build() -> dict[str, object]:
        out: dict[str, object] = {p.name: p.default for p in SLIDERS}
        out.update(defaults(), mode=mode)
        out.update({p.name: p.default for p in MENUS})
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
