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
the expressions are parsed, never run as Python, and a format is read, never run to check it.

Whatever a lesson file holds, reading it is quick and small: a claim or a placeholder's expression
has at most MAX_EXPRESSION characters and MAX_DEPTH nested operators, its numbers are finite floats,
a format's width and precision are at most MAX_WIDTH and MAX_PRECISION, and a text has at most
MAX_PLACEHOLDERS placeholders, each filled with at most MAX_FILLED characters.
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

from ..text.numbers import readable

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
"""The live charts (`app.charts.styles.CHARTS`) that draw each metric, any one of which a lesson step that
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
FORMAT = re.compile(
    r"(?:[^\x00-\x1f]?[<>=^])?[-+ ]?z?#?0?(?P<width>\d*)[,_]?(?:\.(?P<precision>\d+))?[eEfFgG%]?"
)
"""A number's format in Python's format mini-language: [[fill]align][sign][z][#][0][width][grouping]
[.precision][type], the type one of a float's e E f F g G % (`format` itself is run only on a format
this matched, with its width and precision within their bounds)."""
MAX_EXPRESSION = 200
"""Longest claim, and longest expression of a placeholder [characters] (the shipped lessons' longest
claim has 37): Python's parser recurses into a long text (3000 minus signs stopped the start)."""
MAX_DEPTH = 20
"""Most operators (+ − × ÷, unary −) nested in one expression: checking and evaluating it recurse
once per level (a sum of n terms nests n − 1)."""
MAX_WIDTH = 30
"""Widest width of a placeholder's format [characters]: the card has room for a number, and a width
of 10¹³ stopped the start (a 20 MB card was sent to every page at 2·10⁷)."""
MAX_PRECISION = 20
"""Largest precision of a placeholder's format [digits]: a float holds 17 significant digits, and a
precision of 10⁹ took 2 GB at every start."""
MAX_PLACEHOLDERS = 20
"""Most placeholders in one text (the shipped lessons quote at most four numbers in a step)."""
MAX_FILLED = 40
"""Longest text one placeholder fills in [characters]: within MAX_WIDTH and MAX_PRECISION, `.20f` still
writes 10³⁰⁰ in 321; a longer text reads in the default format instead (so that a filled text is at
most its own length + MAX_PLACEHOLDERS × MAX_FILLED)."""
QUOTED = 40
"""Longest piece of a lesson's text that a refusal quotes whole [characters] (a longer one: its first
25 and …), so that the refusal stays one short line."""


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
    """The expression `text` as a tree (SyntaxError if it is none; ClaimError if the parser runs out
    of stack or memory, which a text within MAX_EXPRESSION does not make it do)."""
    try:
        with _PARSING:
            return ast.parse(text, mode="eval").body
    except (RecursionError, MemoryError):
        raise ClaimError(f"{_quoted(text)} is nested too deep to read") from None


def _quoted(text: str) -> str:
    """`text` as a refusal quotes it: whole up to QUOTED characters, else its first 25 and …."""
    return repr(text if len(text) <= QUOTED else text[:25] + "…")


class Expression:
    """A parsed expression over names and numbers (`evaluate` it on what `measure` returned)."""

    def __init__(self, text: str) -> None:
        self.text = text.strip()
        if len(self.text) > MAX_EXPRESSION:
            raise ClaimError(
                f"{_quoted(self.text)} has {len(self.text):,} characters; an expression has at most "
                f"{MAX_EXPRESSION} characters"
            )
        try:
            tree = _parse(self.text)
        except SyntaxError:
            raise ClaimError(f"{_quoted(self.text)} is not an expression") from None
        self._tree = tree
        self.names = sorted(set(_checked(tree, self.text)))

    def evaluate(self, values: Mapping[str, float]) -> float:
        """Its value: KeyError naming a name the run does not have, ZeroDivisionError for a division
        by zero; nan where the arithmetic fails otherwise (a value no float holds), which no claim
        holds for."""
        try:
            return _evaluate(self._tree, values)
        except ZeroDivisionError:
            raise
        except ArithmeticError:
            return math.nan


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
        """The claim `text` (ClaimError saying what is wrong with it, and the bound it breaks)."""
        text = text.strip()
        if len(text) > MAX_EXPRESSION:
            raise ClaimError(
                f"claim {_quoted(text)} has {len(text):,} characters; a claim has at most "
                f"{MAX_EXPRESSION} characters"
            )
        try:
            tree = _parse(text)
        except SyntaxError:
            raise ClaimError(f"claim {_quoted(text)} is not a comparison") from None
        if not isinstance(tree, ast.Compare) or len(tree.ops) != 1 or type(tree.ops[0]) not in _COMPARE:
            raise ClaimError(f"claim {_quoted(text)} must be one comparison: a < b, a <= b, a > b or a >= b")
        left = Expression(ast.get_source_segment(text, tree.left) or "")
        right = Expression(ast.get_source_segment(text, tree.comparators[0]) or "")
        return cls(text, left, _COMPARE[type(tree.ops[0])], right)

    def check(self, values: Mapping[str, float]) -> tuple[bool, float, float]:
        """Whether it holds, and the two sides' values (KeyError for a name the run lacks)."""
        a, b = self.left.evaluate(values), self.right.evaluate(values)
        return bool(self.op(a, b)), a, b


def fill(text: str, values: Mapping[str, float] | None) -> str:
    """`text` with each placeholder replaced by its value (None: by "…", the run has not got there)."""

    def one(match: re.Match) -> str:
        if values is None:
            return "…"
        try:
            spec = _spec(match)
            value = Expression(match[1]).evaluate(values)
        except (KeyError, ClaimError, ArithmeticError):
            return "–"
        if math.isnan(value):
            return "–"
        if math.isinf(value):
            return "not yet"
        filled = readable(value, spec)
        return filled if len(filled) <= MAX_FILLED else readable(value)

    return PLACEHOLDER.sub(one, text)


def placeholders(text: str) -> list[Expression]:
    """The expressions of a text's placeholders (ClaimError for a malformed one, a bad format, or
    more than MAX_PLACEHOLDERS)."""
    matches = list(PLACEHOLDER.finditer(text))
    if len(matches) > MAX_PLACEHOLDERS:
        raise ClaimError(f"at most {MAX_PLACEHOLDERS} placeholders in a text, got {len(matches):,}")
    out = []
    for match in matches:
        out.append(Expression(match[1]))
        _spec(match)
    return out


def _spec(match: re.Match) -> str:
    """A placeholder's format (".3g" if it names none), read against FORMAT and its bounds and only
    then tried; ClaimError if it is no number format or too wide or too precise."""
    spec = match[2] or ".3g"
    form = FORMAT.fullmatch(spec)
    if form is None:
        raise ClaimError(f"{_quoted(match[0])}: {_quoted(spec)} is not a number format")
    if not _at_most(form["width"], MAX_WIDTH) or not _at_most(form["precision"] or "", MAX_PRECISION):
        raise ClaimError(
            f"{_quoted(match[0])}: a format's width is at most {MAX_WIDTH} and its precision at most "
            f"{MAX_PRECISION}"
        )
    try:
        format(1.0, spec)  # (within the bounds: at most MAX_WIDTH + MAX_PRECISION characters or so)
    except ValueError:  # e.g. z before Python 3.11
        raise ClaimError(f"{_quoted(match[0])}: {_quoted(spec)} is not a number format") from None
    return spec


def _at_most(digits: str, bound: int) -> bool:
    """Whether the number `digits` writes (none: 0) is at most `bound`, without converting a long one."""
    digits = digits.lstrip("0")
    return len(digits) <= len(str(bound)) and int(digits or 0) <= bound


def _checked(tree: ast.expr, text: str) -> list[str]:
    """The names an expression reads, its numbers made floats (ClaimError for anything but names,
    finite numbers and + − × ÷, or for operators nested deeper than MAX_DEPTH). A loop, not a
    recursion: a tree of any depth is refused, never a RecursionError."""
    names: list[str] = []
    stack: list[tuple[ast.AST, int]] = [(tree, 0)]
    while stack:
        node, depth = stack.pop()
        if (
            isinstance(node, ast.Constant)
            and isinstance(node.value, (int, float))
            and not isinstance(node.value, bool)
        ):
            node.value = _finite(node.value, ast.get_source_segment(text, node) or str(node.value))
            continue
        if isinstance(node, ast.BinOp) and type(node.op) in _ARITHMETIC:
            operands = [node.left, node.right]
        elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
            operands = [node.operand]
        else:
            names.append(_checked_name(node, text))
            continue
        if depth == MAX_DEPTH:
            raise ClaimError(f"{_quoted(text)} nests more than {MAX_DEPTH} operators")
        stack += [(operand, depth + 1) for operand in operands]
    return names


def _finite(value: float, source: str) -> float:
    """A number of an expression, written `source`, as a float (ClaimError if no float holds it: a
    400-digit integer, 1e999)."""
    try:
        number = float(value)
    except OverflowError:
        number = math.inf
    if not math.isfinite(number):
        raise ClaimError(f"{_quoted(source)} is not a finite number (a float holds at most about 1.8·10³⁰⁸)")
    return number


def _checked_name(node: ast.AST, text: str) -> str:
    """The name `node` reads (ClaimError if it is no name of a controller's metric)."""
    name = _name(node)
    if name is None:
        raise ClaimError(
            f"{_quoted(text)}: only names such as usosmo.rms_error, numbers and + - * / are allowed"
        )
    parts = name.split("[")[0].split(".")
    controllers = parts[1:-1] if parts[0] == "pinned" else parts[:-1]
    if len(controllers) != 1 or controllers[0] not in REGISTRY or parts[-1] not in METRICS:
        raise ClaimError(
            f"{_quoted(text)}: {name} is not <controller>.<metric> (controllers {', '.join(REGISTRY)}; "
            f"metrics {', '.join(METRICS)})"
        )
    return name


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
        return float(node.value)  # type: ignore[arg-type]  # a float: made one when parsed
    if isinstance(node, ast.BinOp):
        return _ARITHMETIC[type(node.op)](_evaluate(node.left, values), _evaluate(node.right, values))
    if isinstance(node, ast.UnaryOp):
        return -_evaluate(node.operand, values)
    name = _name(node)
    assert name is not None  # checked when parsed
    return values[name]
