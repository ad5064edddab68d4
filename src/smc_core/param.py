"""How a setting is declared: its symbol, unit, range and help, carried by its dataclass field.

A settings dataclass declares each tunable field once,

    beta: float | tuple[float, ...] = field(
        default=10.0, metadata=param("β", "1/s", "slope of the sliding surface s = ė + β e", 0.5, 50.0)
    )

and everything that shows or reads that setting derives from the declaration (`parameters.PARAMETERS`):
the command-line flags, the sweep's parameters, the dashboard's sliders and per-joint folders, the
presets, the equations panel and the names in CSV and JSON files. `validate` checks an instance's
declared fields, so the bounds are declared there too.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Literal

from . import _validate as check
from .errors import ConfigError

KEY = "smc_lab"
"""The key of a field's metadata that holds its Param."""


@dataclass(frozen=True)
class Param:
    """One setting as people see it. For a choice (`choices`), lo, hi and step are unused."""

    symbol: str
    """The letter's symbol, in Unicode ("β", "π₁", "k_d")."""
    unit: str
    """Its unit ("1/s", "rad/s²"), empty when it has none."""
    help: str
    """One line: what it is."""
    lo: float = 0.0
    """Lower end of the range a slider offers."""
    hi: float = 1.0
    """Upper end of the range a slider offers (values beyond it are still valid)."""
    step: float = 0.01
    """A slider's step."""
    word: str = ""
    """A word beside the symbol on a slider ("slope")."""
    bound: Literal["positive", "non_negative", "fraction"] = "non_negative"
    """What values are valid: > 0, >= 0, or strictly between 0 and 1 (an exponent such as a)."""
    per_joint: bool = False
    """Whether it may take one value per joint (a tuple)."""
    choices: tuple[tuple[str, str], ...] = ()
    """For a choice: (value, how a menu names it) pairs; empty for a number."""
    integer: bool = False
    """Whether it takes whole numbers only (a count: steps, bits, a seed)."""

    @property
    def label(self) -> str:
        """The symbol and the unit, for an axis or a table: "β [1/s]"."""
        return f"{self.symbol} [{self.unit}]" if self.unit else self.symbol


def param(
    symbol: str,
    unit: str,
    help: str,
    lo: float = 0.0,
    hi: float = 1.0,
    step: float = 0.01,
    *,
    word: str = "",
    bound: Literal["positive", "non_negative", "fraction"] = "non_negative",
    per_joint: bool = False,
    choices: tuple[tuple[str, str], ...] = (),
    integer: bool = False,
) -> dict[str, Param]:
    """The metadata of a declared field: `field(default=..., metadata=param(...))`."""
    return {KEY: Param(symbol, unit, help, lo, hi, step, word, bound, per_joint, choices, integer)}


def declared(cls: type) -> list[tuple[str, Param, Any]]:
    """(field name, Param, default) of each declared field of the dataclass `cls`, in order."""
    out = []
    for f in dataclasses.fields(cls):
        if KEY in f.metadata:
            default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[misc,operator]
            out.append((f.name, f.metadata[KEY], default))
    return out


_BOUNDS = {"positive": check.positive, "non_negative": check.non_negative, "fraction": check.fraction}
"""The check of each `Param.bound`."""


def validate(instance: object) -> None:
    """Raise ConfigError unless every declared field of `instance` holds a valid value."""
    owner = type(instance).__name__
    for name, p, _ in declared(type(instance)):
        value = getattr(instance, name)
        if p.choices:
            values = [v for v, _ in p.choices]
            if value not in values:
                raise ConfigError(f"{owner}.{name} must be one of {', '.join(values)}, got {value!r}")
        elif p.per_joint:
            check.gain(owner, name, value, check=_BOUNDS[p.bound])
        else:
            _BOUNDS[p.bound](owner, name, value)
        if p.integer and not float(value).is_integer():
            raise ConfigError(f"{owner}.{name} must be a whole number, got {value!r}")
