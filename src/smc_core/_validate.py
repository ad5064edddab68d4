"""Validation helpers shared by the settings dataclasses (private)."""

from __future__ import annotations

import math

from .errors import ConfigError


def finite(owner: str, name: str, value: float) -> None:
    """Raise ConfigError unless `value` is a finite real number."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{owner}.{name} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise ConfigError(f"{owner}.{name} must be finite, got {value!r}")


def positive(owner: str, name: str, value: float) -> None:
    """Raise ConfigError unless `value` is finite and > 0."""
    finite(owner, name, value)
    if value <= 0:
        raise ConfigError(f"{owner}.{name} must be > 0, got {value!r}")


def non_negative(owner: str, name: str, value: float) -> None:
    """Raise ConfigError unless `value` is finite and >= 0."""
    finite(owner, name, value)
    if value < 0:
        raise ConfigError(f"{owner}.{name} must be >= 0, got {value!r}")


def gain(owner: str, name: str, value, *, strictly_positive: bool = False) -> None:
    """A gain: one number for every joint, or a tuple of numbers, one per joint."""
    check = positive if strictly_positive else non_negative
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
