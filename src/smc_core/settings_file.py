"""A run's settings as a JSON file: every field of SimConfig, the arm, and which controllers run.

    {"smc_lab_settings": 1, "robot": {"name": "arm3", ...}, "controllers": ["smc", "usosmo"],
     "config": {"dt": 0.001, "smc": {"beta": 10.0, ...}, "task": {"kind": "cartesian", ...}, ...}}

`dumps` writes one (the dashboard's "Save settings"); `loads` reads one back into the same
SimConfig, to the bit (floats are written as the shortest text that reads back to them), with the
dataclasses' own validation: any mistake (an unknown key, a wrong type, a negative gain) is one
ConfigError naming the key, and nothing is applied. `smc-sim run --config FILE` runs a file.
"""

from __future__ import annotations

import dataclasses
import json
import math
import types
import typing
from typing import Any, NamedTuple

from .controllers import LETTERS_PAIR, REGISTRY
from .errors import ConfigError
from .simulation import SimConfig
from .trajectory import CartesianTask, JointTask

VERSION = 1
MAX_BYTES = 1_000_000
"""Largest settings file read [bytes] (a real one is about 2 kB)."""
TASKS: dict[str, type] = {"cartesian": CartesianTask, "joint": JointTask}


class RobotChoice(NamedTuple):
    """Which arm a settings file is for: a named one, or a URDF with its frame and locks."""

    name: str
    """A name of `robots.ROBOTS`, or "custom" for `urdf`."""
    urdf: str | None = None
    ee_frame: str | None = None
    lock: tuple[tuple[str, float], ...] = ()


class Settings(NamedTuple):
    robot: RobotChoice
    controllers: tuple[str, ...]
    config: SimConfig


def dumps(settings: Settings) -> str:
    """The settings as JSON text (indented, keys in field order)."""
    robot = {"name": settings.robot.name}
    if settings.robot.urdf is not None:
        robot |= {"urdf": settings.robot.urdf, "ee_frame": settings.robot.ee_frame or "ee"}
    if settings.robot.lock:
        robot["lock"] = {name: value for name, value in settings.robot.lock}  # type: ignore[assignment]
    out = {
        "smc_lab_settings": VERSION,
        "robot": robot,
        "controllers": list(settings.controllers),
        "config": _plain(settings.config),
    }
    return json.dumps(out, indent=1, allow_nan=False) + "\n"


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        out = {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
        kind = next((k for k, cls in TASKS.items() if isinstance(value, cls)), None)
        return {"kind": kind, **out} if kind else out
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


def loads(text: str | bytes) -> Settings:
    """Settings from JSON text; ConfigError (one line, naming the key) for anything wrong."""
    if len(text) > MAX_BYTES:
        raise ConfigError(f"settings file: larger than {MAX_BYTES // 1000} kB, not a settings file")
    try:
        data = json.loads(text)
    except (ValueError, UnicodeDecodeError) as exc:
        raise ConfigError(f"settings file: not JSON ({exc})") from None
    except RecursionError:
        raise ConfigError("settings file: nested too deeply to be settings") from None
    if not isinstance(data, dict) or data.get("smc_lab_settings") != VERSION:
        raise ConfigError(f'settings file: not smc-lab settings (no "smc_lab_settings": {VERSION})')
    unknown = set(data) - {"smc_lab_settings", "robot", "controllers", "config"}
    if unknown:
        raise ConfigError(f"settings file: unknown key {sorted(unknown)[0]!r}")
    robot = _robot(data.get("robot", {"name": "arm3"}))
    controllers = data.get("controllers", list(LETTERS_PAIR))
    if (
        not isinstance(controllers, list)
        or not controllers
        or any(c not in REGISTRY for c in controllers)
        or len(set(controllers)) != len(controllers)
    ):
        raise ConfigError(f"settings file: controllers must be a list of {', '.join(REGISTRY)}, each once")
    config = _build(SimConfig, data.get("config", {}), "config")
    return Settings(robot, tuple(controllers), dataclasses.replace(config, controller=controllers[-1]))


def _robot(data: Any) -> RobotChoice:
    if not isinstance(data, dict) or not isinstance(data.get("name"), str):
        raise ConfigError('settings file: robot must be {"name": ...}')
    unknown = set(data) - {"name", "urdf", "ee_frame", "lock"}
    if unknown:
        raise ConfigError(f"settings file: unknown key robot.{sorted(unknown)[0]}")
    lock = data.get("lock", {})
    if not isinstance(lock, dict) or not all(
        isinstance(k, str) and isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        for k, v in lock.items()
    ):
        raise ConfigError("settings file: robot.lock must map joint names to finite angles")
    for key in ("urdf", "ee_frame"):
        if data.get(key) is not None and not isinstance(data[key], str):
            raise ConfigError(f"settings file: robot.{key} must be text")
    return RobotChoice(data["name"], data.get("urdf"), data.get("ee_frame"), tuple(sorted(lock.items())))


def _build(cls: type, data: Any, where: str) -> Any:
    """An instance of the dataclass `cls` from a JSON object (missing keys take the defaults)."""
    if not isinstance(data, dict):
        raise ConfigError(f"settings file: {where} must be an object")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = set(data) - names - ({"kind"} if cls in TASKS.values() else set())
    if unknown:
        raise ConfigError(f"settings file: unknown key {where}.{sorted(unknown)[0]}")
    values = {name: _convert(hints[name], data[name], f"{where}.{name}") for name in names if name in data}
    try:
        return cls(**values)
    except ConfigError as exc:
        raise ConfigError(f"settings file: {exc}") from None
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"settings file: {where}: {exc}") from None


def _convert(hint: Any, value: Any, where: str) -> Any:
    """A JSON value as the annotated type (lists become tuples); ConfigError if it cannot be."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        if all(isinstance(a, type) and dataclasses.is_dataclass(a) for a in args if a is not type(None)):
            kind = value.get("kind") if isinstance(value, dict) else None
            if kind not in TASKS:
                raise ConfigError(f"settings file: {where}.kind must be one of {', '.join(TASKS)}")
            return _build(TASKS[kind], value, where)
        if float in args and isinstance(value, (int, float)) and not isinstance(value, bool):
            return _convert(float, value, where)  # (a number's own error, say too large, says more)
        for option in args:  # a number or a tuple of numbers: whichever matches the JSON
            if option is type(None):
                continue
            try:
                return _convert(option, value, where)
            except ConfigError:
                continue
        raise ConfigError(f"settings file: {where} has the wrong type ({type(value).__name__})")
    if origin is tuple:
        if not isinstance(value, list):
            raise ConfigError(f"settings file: {where} must be a list")
        item = args[0]
        return tuple(_convert(item, v, f"{where}[{i}]") for i, v in enumerate(value))
    if origin is typing.Literal:
        if value not in args:
            raise ConfigError(f"settings file: {where} must be one of {', '.join(map(str, args))}")
        return value
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        return _build(hint, value, where)
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"settings file: {where} must be a number")
        try:
            return float(value)
        except OverflowError:  # an integer of hundreds of digits
            raise ConfigError(f"settings file: {where} is too large a number") from None
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"settings file: {where} must be a whole number")
        return value
    if hint is bool or hint is str:
        if not isinstance(value, hint):
            raise ConfigError(f"settings file: {where} must be {'true or false' if hint is bool else 'text'}")
        return value
    raise ConfigError(f"settings file: {where} has a type the file cannot hold")
