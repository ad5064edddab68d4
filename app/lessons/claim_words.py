"""A lesson's claims in words, beside their syntax: "the SMC's reaching time above 4 s: not reached
yet" for `smc.reach_time > 4` (app/lessons/claims.py parses and checks them)."""

from __future__ import annotations

import math
import operator
import re

from smc_core import REGISTRY
from smc_core.metrics import METRICS as INFO

from ..text.numbers import readable
from .claims import METRICS, Claim

_WORDS = {
    "rms_error": "RMS joint error",
    "torque_tv": "torque variation",
    "observer_rms": "observer RMS error",
    "switch_rate": "sign changes of s",
    "max_abs_s": "max |s|",
    "reach_time": "reaching time",
    "chatter": "chattering of s (RMS)",
    "chatter_hz": "chattering frequency of s",
    "torque_chatter": "chattering of the applied τ (RMS)",
}
"""Each claim metric in a sentence's words (its unit is the Live metrics table's)."""
_OP_WORDS = {operator.lt: "below", operator.le: "at most", operator.gt: "above", operator.ge: "at least"}
_NAME = re.compile(r"^(pinned\.)?(\w+)\.(\w+)(?:\[(\d+)\])?$")


def _name_words(name: str) -> tuple[str, str]:
    """ "the SMC's reaching time" and its unit "s" for smc.reach_time; joint j's for [j]."""
    pinned, law, key, joint = _NAME.match(name).groups()  # type: ignore[union-attr]
    who = (REGISTRY[law].label if law in REGISTRY else law) + "'s"
    where = f" of joint {joint}" if joint else ""
    return f"{'the pinned ' if pinned else ''}{who} {_WORDS[key]}{where}", INFO[METRICS[key]].unit


def in_words(claim: Claim, value: float) -> str:
    """The claim as a sentence's words, with its left side's value in them: "the SMC's reaching
    time above 4 s: not reached yet" for smc.reach_time > 4 (inf), "the SMC's torque variation ÷
    the USOSMO-SMC's torque variation above 50: 138" for a ratio (a unit only for one name)."""
    left = claim.left.text
    unit = _name_words(left)[1] if _NAME.match(left) else ""
    suffix = f" {unit}" if unit else ""
    if math.isinf(value) and unit == "s":
        measured = "not reached yet"
    elif math.isnan(value):
        measured = "not a number"
    else:
        measured = readable(value) + suffix
    try:
        bound = readable(float(claim.right.text)) + suffix
    except ValueError:  # an expression of names
        bound = _expression_words(claim.right.text)
    return f"{_expression_words(left)} {_OP_WORDS[claim.op]} {bound}: {measured}"


def _expression_words(text: str) -> str:
    """An expression with each name in words, ÷ and × for / and *."""
    words = re.sub(r"(pinned\.)?[A-Za-z_]\w*\.\w+(?:\[\d+\])?", lambda m: _name_words(m[0])[0], text)
    return words.replace("/", "÷").replace("*", "×")
