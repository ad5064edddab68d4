"""Write what `smc-sim tune` finds at its defaults, as the snippet docs/tune.md includes.

    .venv/bin/python scripts/tune_findings.py          # writes docs/figures/tune.md and docs/front.png

The search is the command's defaults: the letter's run of 5 s on the arm3, the SMC and the
USOSMO-SMC, beta 1-40, Gamma 1-60, rho 0-5, 2000 candidates, seed 0. tests/test_docs_numbers.py
runs the same search and fails when the committed sentences differ in a word, or in a number by more
than the search's spread between CPUs. A search's counts (how many points a front has, how many of
them beat the letter's) change with the last bits of its runs, which steer the candidates it draws
next: these sentences state what holds on every machine, the dominance and its direction.
"""

from __future__ import annotations

import sys
from pathlib import Path

from smc_core import SimConfig
from smc_core.controllers import REGISTRY
from smc_core.figures import front_figure
from smc_core.tune import DEFAULT_RANGES, TuneResult, TuneSpec, ranges_from, run_tune
from smc_core.tune_files import summary

ROOT = Path(__file__).resolve().parents[1]
BASE = SimConfig(duration=5.0)
SPEC = TuneSpec(ranges=ranges_from(DEFAULT_RANGES))


def search(workers: int = 1) -> TuneResult:
    """The default search (the same trials whatever the number of workers)."""
    return run_tune(BASE, SPEC, workers=workers)


def findings(result: TuneResult) -> str:
    """The snippet: what the fronts show, in sentences, every number from `summary`."""
    s = summary(result)
    per = s["controllers"]
    smc = per["smc"]
    lines = [
        f"At the defaults ({', '.join(DEFAULT_RANGES)}; {s['budget']} candidates of {BASE.duration:g} s "
        f"runs, {smc['trials']} per controller; the letter's plant alone, no robust family), the "
        f"USOSMO-SMC's front dominates {s['dominates']['usosmo>smc']:.0%} of the SMC's front, and the "
        f"conventional SMC's dominates {s['dominates']['smc>usosmo']:.0%} of the USOSMO-SMC's"
        + (
            ": over this range, for every trade-off the conventional SMC reaches, the observer-fed law "
            "has one as good on both metrics and better on at least one."
            if s["dominates"]["usosmo>smc"] == 1.0
            else "."
        ),
    ]
    for name, info in ((n, per[n]) for n in ("smc", "usosmo")):
        label = REGISTRY[name].label
        letter = info["letter"]
        where = (
            "lies on its front"
            if info["letter_on_front"]
            else "is dominated by points of its front (each as good on both metrics and better on one)"
        )
        lines.append(
            f"The letter's Table 1 under the {label} (RMS error {letter['rms_error_joint']:.2g} rad, torque "
            f"variation {letter['torque_tv_per_s']:.3g} N m/s) {where}; the front reaches "
            f"{info['best']['rms_error_joint']:.2g} rad at its most precise and "
            f"{info['best']['torque_tv_per_s']:.3g} N m/s at its smoothest."
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    import os

    result = search(workers=os.cpu_count() or 1)
    (ROOT / "docs" / "figures" / "tune.md").write_text(findings(result))
    front_figure(result, ROOT / "docs" / "front.png", effects=BASE.arm.in_words())
    print(findings(result), file=sys.stdout)


if __name__ == "__main__":
    main()
