"""Validation helpers shared by the settings dataclasses (private)."""

from __future__ import annotations

import math
from collections.abc import Callable

from .errors import ConfigError


def finite(owner: str, name: str, value: float) -> None:
    """Raise ConfigError unless `value` is a finite real number (an int too large for a float is not)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{owner}.{name} must be a number, got {value!r}")
    try:
        ok = math.isfinite(value) and math.isfinite(float(value))
    except OverflowError:
        ok = False
    if not ok:
        shown = (
            f"{value!r}"
            if isinstance(value, float) or abs(value) < 10**30
            else "an integer beyond float range"
        )
        raise ConfigError(f"{owner}.{name} must be finite, got {shown}")


def numbers(owner: str, name: str, value, *, length: int | None = None) -> None:
    """Raise ConfigError unless `value` is a tuple of finite numbers (of `length` entries, if given)."""
    if not isinstance(value, tuple):
        raise ConfigError(f"{owner}.{name} must be a tuple of numbers, got {value!r}")
    if length is not None and len(value) != length:
        raise ConfigError(f"{owner}.{name} must have {length} entries, got {len(value)}")
    for i, x in enumerate(value):
        finite(owner, f"{name}[{i}]", x)


def positive(owner: str, name: str, value: float) -> None:
    """Raise ConfigError unless `value` is finite and > 0."""
    finite(owner, name, value)
    if value <= 0:
        raise ConfigError(f"{owner}.{name} must be > 0, got {value!r}")


def fraction(owner: str, name: str, value: float) -> None:
    """Raise ConfigError unless `value` is finite and strictly between 0 and 1."""
    finite(owner, name, value)
    if not 0 < value < 1:
        raise ConfigError(f"{owner}.{name} must be between 0 and 1 (both excluded), got {value!r}")


def non_negative(owner: str, name: str, value: float) -> None:
    """Raise ConfigError unless `value` is finite and >= 0."""
    finite(owner, name, value)
    if value < 0:
        raise ConfigError(f"{owner}.{name} must be >= 0, got {value!r}")


def gain(owner: str, name: str, value, *, check: Callable[[str, str, float], None] = non_negative) -> None:
    """A gain: one number for every joint, or a tuple of numbers, one per joint, each passing
    `check` (non_negative, positive or fraction)."""
    if isinstance(value, tuple):
        if not value:
            raise ConfigError(f"{owner}.{name} must be a number or a non-empty tuple, got ()")
        for j, x in enumerate(value):
            check(owner, f"{name}[{j}]", x)
    else:
        check(owner, name, value)


def per_joint(owner: str, name: str, value, n: int) -> tuple[float, ...]:
    """The gain as n values (a number is repeated); ConfigError if a tuple has another length."""
    if isinstance(value, tuple):
        if len(value) != n:
            raise ConfigError(f"{owner}.{name} has {len(value)} values, the arm has {n} joints")
        return tuple(float(x) for x in value)
    return (float(value),) * n
