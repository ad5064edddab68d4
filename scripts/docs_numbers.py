"""Write the numbers the documentation states about the default runs, as snippets it includes.

    .venv/bin/python scripts/docs_numbers.py          # writes docs/figures/{reaching,estimation,three}.md

Every number in these sentences is measured here, from the runs `smc-sim run --controller all`
makes at the defaults (the letter's Table 1, 20 s at dt = 1 ms); tests/test_docs_numbers.py
recomputes the snippets and fails when the committed ones differ, so the prose cannot drift from
what the code does. A claim the runs contradict (the reaching band below the SMC's chattering, say)
stops the script instead of being written.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from smc_core import SimConfig, run_controllers
from smc_core.controllers import switching_gain
from smc_core.experiment import RunResult
from smc_core.figures import metrics_table
from smc_core.metrics import REACH_THRESHOLD

OUT = Path(__file__).resolve().parents[1] / "docs" / "figures"


def span(values, fmt: str) -> str:
    """ "0.05–0.08" for the smallest and the largest of `values`, one number when both read the same."""
    lo, hi = format(float(np.min(values)), fmt), format(float(np.max(values)), fmt)
    return lo if lo == hi else f"{lo}–{hi}"


def _m(run: RunResult, key: str) -> np.ndarray:
    return np.asarray(run.metrics[key], dtype=float)


def reaching(smc: RunResult, usosmo: RunResult, sta: RunResult) -> str:
    """Why the reaching threshold is where it is, and when each law reaches it."""
    config = smc.config
    band = _m(smc, "max_abs_s")
    if not band.max() < REACH_THRESHOLD:
        raise SystemExit(
            f"the SMC's |s| reaches {band.max():.3g} rad/s, above the threshold: rewrite the text"
        )
    step = float(np.max(switching_gain("smc", config.smc))) * config.dt
    s0 = float(np.max(np.abs(smc.log.array("s")[0])))
    others = np.concatenate([_m(usosmo, "max_abs_s"), _m(sta, "max_abs_s")])
    return (
        f"The reaching threshold {REACH_THRESHOLD:g} rad/s sits above the conventional SMC's discrete "
        f"chattering band at dt = {config.dt * 1e3:g} ms (each step its switching term throws s by about "
        f"(δ + ρ)·dt = {step:.2g} rad/s) and is {REACH_THRESHOLD / s0:.0%} of the letter's initial "
        f"|s| ≈ {s0:.2g} rad/s. At the "
        f"defaults every joint reaches it in {span(_m(smc, 'reach_time'), '.2f')} s under the SMC (its "
        f"switching gain δ + ρ = {step / config.dt:g} is large), {span(_m(usosmo, 'reach_time'), '.2f')} s "
        f"under the USOSMO-SMC and {span(_m(sta, 'reach_time'), '.2f')} s under the super-twisting SMC; in "
        f"the steady state max |s| is {span(band, '.2g')} rad/s for the SMC (joint by joint) and "
        f"{span(others, '.2g')} rad/s for the other two.\n"
    )


def estimation(smc: RunResult, usosmo: RunResult) -> str:
    """How much better the observer-fed law does, and how closely δ̂ follows δ."""
    error = _m(smc, "rms_error_joint") / _m(usosmo, "rms_error_joint")
    tv = _m(smc, "torque_tv_per_s") / _m(usosmo, "torque_tv_per_s")
    delta = float(np.max(np.abs(usosmo.log.array("delta"))))
    k = float(np.max(switching_gain("smc", smc.config.smc)))
    return (
        f"The observer-fed controller's joint error is {span(error, '.0f')}× smaller and its torque "
        f"varies {span(tv, '.0f')}× less, joint by joint (the SMC chatters with its switching gain "
        f"δ + ρ = {k:g}); δ̂ follows δ (up to {delta:.0f} rad/s²) within "
        f"{span(_m(usosmo, 'rms_estimation_error'), '.2g')} rad/s² RMS.\n"
    )


def three(smc: RunResult, usosmo: RunResult, sta: RunResult) -> str:
    """The three laws' table, and the super-twisting SMC against the USOSMO-SMC."""
    g = sta.config.smc
    error = _m(sta, "rms_error_joint") / _m(usosmo, "rms_error_joint")
    tv = _m(sta, "torque_tv_per_s") / _m(usosmo, "torque_tv_per_s")
    return (
        f"At the letter's defaults and λ₁ = {g.lambda1:g}, λ₂ = {g.lambda2:g} "
        f"(t ≥ {sta.metrics['metrics_from_s']:g} s of the {sta.config.duration:g} s run):\n\n"
        + metrics_table([smc, usosmo, sta], ("rms_error_joint", "torque_tv_per_s"))
        + f"\nOn this task its joint error is {span(error, '.2g')} times the USOSMO-SMC's, with "
        f"{span(tv, '.2g')} times its torque variation, joint by joint.\n"
    )


def snippets() -> dict[str, str]:
    """Each snippet's file name and text, from the default runs."""
    smc, usosmo, sta = run_controllers(SimConfig(), ("smc", "usosmo", "sta"))
    return {
        "reaching.md": reaching(smc, usosmo, sta),
        "estimation.md": estimation(smc, usosmo),
        "three.md": three(smc, usosmo, sta),
    }


def main() -> None:
    for name, text in snippets().items():
        (OUT / name).write_text(text)
        print(f"wrote docs/figures/{name}", file=sys.stderr)


if __name__ == "__main__":
    main()
