"""Every tunable setting of a run, by one name, gathered from the settings dataclasses' declarations.

The name ("beta", "disturbance_scale") is the field's: it is the command-line flag (`--beta`,
`--disturbance-scale`), the sweep's parameter, the dashboard's control key and the column name in
sweep.csv. Adding a field declared with `param(...)` to SmcGains, ObserverGains or PlantSettings
makes it appear in all of those (RealArmSettings' too: the real arm's effects).
"""

from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple

from .controllers import SmcGains
from .observer import ObserverGains
from .param import Param, declared
from .plant import PlantSettings
from .real_arm import RealArmSettings

SECTIONS: dict[str, type] = {
    "smc": SmcGains,
    "observer": ObserverGains,
    "plant": PlantSettings,
    "arm": RealArmSettings,
}
"""SimConfig's field for each settings dataclass that declares parameters."""


class Parameter(NamedTuple):
    """A declared setting and where it lives."""

    name: str
    """Its name everywhere (the dataclass field's)."""
    section: str
    """The SimConfig field holding it: "smc", "observer", "plant" or "arm"."""
    spec: Param
    """Its declaration: symbol, unit, help, range."""
    default: Any
    """The dataclass default (the letter's value)."""

    @property
    def flag(self) -> str:
        """The command-line flag: "--delta-bound"."""
        return "--" + self.name.replace("_", "-")

    @property
    def title(self) -> str:
        """The symbol and a word, for a slider: "β slope"; a count with its unit too, which the
        number alone does not say: "k_τ delay [control periods]", "b encoder [bits]"."""
        title = f"{self.spec.symbol} {self.spec.word}".strip()
        return f"{title} [{self.spec.unit}]" if self.spec.integer and self.spec.unit else title

    @property
    def hint(self) -> str:
        """The help with the unit, for a tooltip."""
        return f"{self.spec.help} [{self.spec.unit}]" if self.spec.unit else self.spec.help

    def get(self, config: Any) -> Any:
        """Its value in a SimConfig."""
        return getattr(getattr(config, self.section), self.name)


PARAMETERS: dict[str, Parameter] = {
    name: Parameter(name, section, p, default)
    for section, cls in SECTIONS.items()
    for name, p, default in declared(cls)
}
"""Every declared setting, by name, in declaration order (controller, observer, plant)."""

NUMBERS: dict[str, Parameter] = {n: p for n, p in PARAMETERS.items() if not p.spec.choices}
"""The numeric ones (what a sweep or a slider can vary)."""


def set_parameters(config: Any, values: dict[str, Any]) -> Any:
    """`config` (a SimConfig) with `values` ({name: value}) set, validated by the dataclasses.

    Raises ConfigError (from the dataclasses) for a bad value and KeyError for an unknown name.
    """
    by_section: dict[str, dict[str, Any]] = {}
    for name, value in values.items():
        by_section.setdefault(PARAMETERS[name].section, {})[name] = value
    return dataclasses.replace(
        config,
        **{s: dataclasses.replace(getattr(config, s), **fields) for s, fields in by_section.items()},
    )
