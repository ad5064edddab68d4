"""A generated page of the docs against a fresh run: the words the same, each number within its tolerance.

Floating-point results differ in their last bits between CPUs (OpenBLAS picks its kernels per CPU,
numpy its SIMD loops), and a chattering loop or a search amplifies them. So a test that recomputes
what the docs state compares each number with the tolerance its quantity deserves, and the words,
which carry the findings, exactly.
"""

from __future__ import annotations

import re
from collections.abc import Callable

NUMBER = re.compile(r"\d+(?:\.\d+)?(?:e[+-]?\d+)?")
"""A number as the generators print it: 12, 0.00282, 9.42e+04 (a sign is part of the words)."""


def mismatches(committed: str, fresh: str, tolerance: float | Callable[[str], float]) -> list[str]:
    """What differs between two texts: a line whose words differ, or a number further from its
    committed value than `tolerance` (relative; a function of the committed line for one that
    depends on the row). Empty when they agree."""
    rel = tolerance if callable(tolerance) else (lambda _line, t=tolerance: t)
    old, new = committed.splitlines(), fresh.splitlines()
    if len(old) != len(new):
        return [f"{len(old)} lines committed, {len(new)} now"]
    found = []
    for a, b in zip(old, new, strict=True):
        if NUMBER.sub("#", a) != NUMBER.sub("#", b):
            found.append(f"words differ:\n  committed: {a}\n  now:       {b}")
            continue
        bound = rel(a)
        for x, y in zip(NUMBER.findall(a), NUMBER.findall(b), strict=True):
            u, v = float(x), float(y)
            if abs(u - v) > bound * max(abs(u), abs(v)):
                found.append(f"{x} is now {y} (more than {bound:.0%} apart) in: {a}")
    return found


def assert_matches(committed: str, fresh: str, tolerance: float | Callable[[str], float], fix: str) -> None:
    """Fail with every mismatch listed and the command that writes the page again."""
    found = mismatches(committed, fresh, tolerance)
    assert not found, f"{fix}; or widen the tolerance if the quantity varies so:\n" + "\n".join(found)
