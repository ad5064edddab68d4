"""What a lesson step says its run shows, as claims that code checks, and numbers filled in from it.

A step names the readouts of the run it paused, with the names of the Live metrics table:

    expect = ["usosmo.rms_error < 1e-5", "smc.torque_tv / usosmo.torque_tv > 50"]
    say = "... it reaches the surface in {smc.reach_time:.2f} s ..."

A name is `<controller>.<metric>` (the worst joint, as the table shows it), `<controller>.<metric>[j]`
(joint j, counted from 1), or `pinned.<controller>.<metric>` (the pinned run over the same span).
The metrics:

    rms_error      RMS joint error [rad]                  torque_tv    torque variation [N m/s]
    observer_rms   observer RMS δ − δ̂ [rad/s²]            switch_rate  sign changes of s [1/s]
    max_abs_s      max |s| [rad/s]                        reach_time   reaching time [s] (inf: not yet)
    chatter        chattering of s, RMS [rad/s]           chatter_hz   its frequency [Hz]
    torque_chatter chattering of the applied τ, RMS [N m]

A claim is one comparison (<, <=, >, >=) between two expressions of names and numbers joined by
+ − × ÷ and parentheses; a placeholder in `say` is such an expression in braces with an optional
format (`{smc.reach_time:.2f}`; by default three significant digits). Nothing else is evaluated:
the expressions are parsed, never run as Python.
"""

from __future__ import annotations

import ast
import math
import operator
import re
import threading
from collections.abc import Mapping
from typing import Any, NamedTuple

from smc_core import REGISTRY
from smc_core.metrics import metric

from .numbers import readable

METRICS = {
    "rms_error": "rms_error_joint",
    "torque_tv": "torque_tv_per_s",
    "observer_rms": "rms_estimation_error",
    "switch_rate": "switch_rate",
    "max_abs_s": "max_abs_s",
    "reach_time": "reach_time",
    "chatter": "chatter_amplitude",
    "chatter_hz": "chatter_frequency",
    "torque_chatter": "torque_chatter_amplitude",
}
"""A claim's metric name, and the live metric it reads (`smc_core.metrics.LiveMetrics`)."""
DRAWN_IN = {
    "rms_error": ("error",),
    "torque_tv": ("tau", "tau_applied"),
    "torque_chatter": ("tau", "tau_applied"),
    "observer_rms": ("estimate",),
    "switch_rate": ("s",),
    "max_abs_s": ("s",),
    "reach_time": ("s",),
    "chatter": ("s",),
    "chatter_hz": ("s",),
}
"""The live charts (`app.charts.CHARTS`) that draw each metric, any one of which a lesson step that
quotes the metric in the Live plots shows."""
_COMPARE = {ast.Lt: operator.lt, ast.LtE: operator.le, ast.Gt: operator.gt, ast.GtE: operator.ge}
_ARITHMETIC = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
}
PLACEHOLDER = re.compile(r"\{([^{}:]+)(?::([^{}]*))?\}")
"""{expression} or {expression:format} in a step's text."""


class ClaimError(ValueError):
    """A claim or a placeholder that is not in the syntax above (the message says where)."""


def measure(snap: Any) -> dict[str, float]:
    """Every name a claim can use, from a snapshot's readouts (`LiveSnapshot.runs[i].metrics`)."""
    values: dict[str, float] = {}
    for run in snap.runs:
        for prefix, record in ((run.name, run.metrics), (f"pinned.{run.name}", run.pinned_metrics)):
            if prefix.startswith("pinned.") and run.pinned is None:
                continue
            for name, key in METRICS.items():
                per_joint = metric(record, key)
                if not per_joint:
                    continue
                if key == "reach_time":  # a joint that has not reached: not yet, later than any time
                    per_joint = [math.inf if math.isnan(v) else v for v in per_joint]
                values[f"{prefix}.{name}"] = max(per_joint)
                for j, v in enumerate(per_joint):
                    values[f"{prefix}.{name}[{j + 1}]"] = v
    return values


_PARSING = threading.Lock()
"""Held while `ast.parse` builds a tree: in CPython 3.11 two threads parsing at once can fail with
SystemError "AST constructor recursion depth mismatch" (python/cpython#106905, a count shared
between threads), and the sandbox builds its pages' views, lessons and claims included, on a
thread each. A page whose view failed so got none."""


def _parse(text: str) -> ast.expr:
    """The expression `text` as a tree (SyntaxError if it is none)."""
    with _PARSING:
        return ast.parse(text, mode="eval").body


class Expression:
    """A parsed expression over names and numbers (`evaluate` it on what `measure` returned)."""

    def __init__(self, text: str) -> None:
        self.text = text.strip()
        try:
            tree = _parse(self.text)
        except SyntaxError:
            raise ClaimError(f"{text!r} is not an expression") from None
        self._tree = tree
        self.names = sorted(set(_names(tree, text)))

    def evaluate(self, values: Mapping[str, float]) -> float:
        """Its value; KeyError naming a name the run does not have."""
        return _evaluate(self._tree, values)


def metric_of(name: str) -> str:
    """The metric a claim's name reads: rms_error for smc.rms_error, pinned.usosmo.rms_error[2]."""
    return name.rsplit(".", 1)[-1].split("[", 1)[0]


class Claim(NamedTuple):
    """One checked statement: `left op right`."""

    text: str
    left: Expression
    op: Any
    right: Expression

    @classmethod
    def parse(cls, text: str) -> Claim:
        try:
            tree = _parse(text.strip())
        except SyntaxError:
            raise ClaimError(f"claim {text!r} is not a comparison") from None
        if not isinstance(tree, ast.Compare) or len(tree.ops) != 1 or type(tree.ops[0]) not in _COMPARE:
            raise ClaimError(f"claim {text!r} must be one comparison: a < b, a <= b, a > b or a >= b")
        left = Expression(ast.get_source_segment(text.strip(), tree.left) or "")
        right = Expression(ast.get_source_segment(text.strip(), tree.comparators[0]) or "")
        return cls(text.strip(), left, _COMPARE[type(tree.ops[0])], right)

    def check(self, values: Mapping[str, float]) -> tuple[bool, float, float]:
        """Whether it holds, and the two sides' values (KeyError for a name the run lacks)."""
        a, b = self.left.evaluate(values), self.right.evaluate(values)
        return bool(self.op(a, b)), a, b


def fill(text: str, values: Mapping[str, float] | None) -> str:
    """`text` with each placeholder replaced by its value (None: by "…", the run has not got there)."""

    def one(match: re.Match) -> str:
        if values is None:
            return "…"
        spec = match[2] or ".3g"
        try:
            value = Expression(match[1]).evaluate(values)
        except (KeyError, ClaimError, ZeroDivisionError):
            return "–"
        return "not yet" if math.isinf(value) else readable(value, spec)

    return PLACEHOLDER.sub(one, text)


def placeholders(text: str) -> list[Expression]:
    """The expressions of a text's placeholders (ClaimError for a malformed one or a bad format)."""
    out = []
    for match in PLACEHOLDER.finditer(text):
        out.append(Expression(match[1]))
        try:
            format(1.0, match[2] or ".3g")
        except ValueError:
            raise ClaimError(f"{match[0]!r}: {match[2]!r} is not a number format") from None
    return out


def _names(node: ast.AST, text: str) -> list[str]:
    """The names an expression reads (ClaimError for anything but names, numbers and + − × ÷)."""
    if (
        isinstance(node, ast.Constant)
        and isinstance(node.value, (int, float))
        and not isinstance(node.value, bool)
    ):
        return []
    if isinstance(node, ast.BinOp) and type(node.op) in _ARITHMETIC:
        return _names(node.left, text) + _names(node.right, text)
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        return _names(node.operand, text)
    name = _name(node)
    if name is None:
        raise ClaimError(f"{text!r}: only names such as usosmo.rms_error, numbers and + - * / are allowed")
    parts = name.split("[")[0].split(".")
    controllers = parts[1:-1] if parts[0] == "pinned" else parts[:-1]
    if len(controllers) != 1 or controllers[0] not in REGISTRY or parts[-1] not in METRICS:
        raise ClaimError(
            f"{text!r}: {name} is not <controller>.<metric> (controllers {', '.join(REGISTRY)}; "
            f"metrics {', '.join(METRICS)})"
        )
    return [name]


def _name(node: ast.AST) -> str | None:
    """`a.b.c` or `a.b[3]` as text, or None if the node is not such a name."""
    if isinstance(node, ast.Subscript):
        base = _name(node.value)
        index = node.slice
        if base is None or not (
            isinstance(index, ast.Constant) and type(index.value) is int and index.value >= 1
        ):
            return None
        return f"{base}[{index.value}]"
    if isinstance(node, ast.Attribute):
        base = _name(node.value)
        return None if base is None else f"{base}.{node.attr}"
    if isinstance(node, ast.Name):
        return node.id
    return None


def _evaluate(node: ast.AST, values: Mapping[str, float]) -> float:
    if isinstance(node, ast.Constant):
        return float(node.value)  # type: ignore[arg-type]  # a number: checked when parsed
    if isinstance(node, ast.BinOp):
        return _ARITHMETIC[type(node.op)](_evaluate(node.left, values), _evaluate(node.right, values))
    if isinstance(node, ast.UnaryOp):
        return -_evaluate(node.operand, values)
    name = _name(node)
    assert name is not None  # checked when parsed
    return values[name]
