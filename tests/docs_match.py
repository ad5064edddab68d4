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


Tolerance = float | Callable[[str, int], float]
"""Relative, for every number; or a function of the committed line and the number's place in it
(0 for its first number) for one that depends on the row or the column."""


def beyond_labels(rel: float, wider: dict[int, float] | None = None) -> Callable[[str, int], float]:
    """A table's tolerance: exact for the numbers of a row's first cell (its label: "17-bit",
    "7-DOF"), `rel` for those of the other cells, and `wider`'s for the cells it names (by their
    place in the row, the label's 0); a line that is not a table row gets `rel`."""

    def tolerance(line: str, k: int) -> float:
        if not line.startswith("|"):
            return rel
        cells = line.split("|")[1:-1]
        counts = [len(NUMBER.findall(c)) for c in cells]
        cell = next((i for i in range(len(cells)) if k < sum(counts[: i + 1])), len(cells))
        return 0.0 if cell == 0 else (wider or {}).get(cell, rel)

    return tolerance


def mismatches(committed: str, fresh: str, tolerance: Tolerance) -> list[str]:
    """What differs between two texts: a line whose words differ, or a number further from its
    committed value than `tolerance` allows. Empty when they agree."""
    rel = tolerance if callable(tolerance) else (lambda _line, _k, t=tolerance: t)
    old, new = committed.splitlines(), fresh.splitlines()
    if len(old) != len(new):
        return [f"{len(old)} lines committed, {len(new)} now"]
    found = []
    for a, b in zip(old, new, strict=True):
        if NUMBER.sub("#", a) != NUMBER.sub("#", b):
            found.append(f"words differ:\n  committed: {a}\n  now:       {b}")
            continue
        for k, (x, y) in enumerate(zip(NUMBER.findall(a), NUMBER.findall(b), strict=True)):
            u, v, bound = float(x), float(y), rel(a, k)
            if abs(u - v) > bound * max(abs(u), abs(v)):
                found.append(f"{x} is now {y} (more than {bound:.0%} apart) in: {a}")
    return found


def assert_matches(committed: str, fresh: str, tolerance: Tolerance, fix: str) -> None:
    """Fail with every mismatch listed and the command that writes the page again."""
    found = mismatches(committed, fresh, tolerance)
    assert not found, f"{fix}; or widen the tolerance if the quantity varies so:\n" + "\n".join(found)
