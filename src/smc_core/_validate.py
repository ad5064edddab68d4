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
