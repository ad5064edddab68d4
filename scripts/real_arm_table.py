"""Write the docs' table of what the letter's comparison becomes on a real arm.

    .venv/bin/python scripts/real_arm_table.py        # writes docs/figures/real-arm.md

SMC, USOSMO-SMC, the super-twisting SMC and the computed-torque PD baseline, each effect of
`smc_core.real_arm` at a realistic size on the letter's arm, and the UR5 at its own torque limits:
`smc-sim run --controller all` at the defaults otherwise (10 s at dt = 1 ms, metrics over t >= 2 s,
the worst joint shown). Nothing in it
is timing, so tests/test_docs_numbers.py recomputes it and fails when the committed file differs.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

from smc_core import SimConfig, run_controllers
from smc_core.metrics import METRICS
from smc_core.real_arm import RealArmSettings
from smc_core.robots import ROBOTS, load_model, robot_config

OUT = Path(__file__).resolve().parents[1] / "docs" / "figures" / "real-arm.md"
DURATION = 10.0
"""Each run [s]."""
_ENC = RealArmSettings(encoder_bits=17.0, velocity="difference")
CONDITIONS: tuple[tuple[str, str, RealArmSettings], ...] = (
    ("ideal (the letter's loop)", "arm3", RealArmSettings()),
    ("motor lag τ_a = 2 ms", "arm3", RealArmSettings(actuator_lag=0.002)),
    ("motor lag τ_a = 5 ms", "arm3", RealArmSettings(actuator_lag=0.005)),
    ("one period of delay", "arm3", RealArmSettings(delay=1.0)),
    ("τ_a = 2 ms and one period of delay", "arm3", RealArmSettings(actuator_lag=0.002, delay=1.0)),
    ("17-bit encoder, differenced velocity", "arm3", _ENC),
    ("17-bit encoder, filtered velocity (100 Hz)", "arm3", dataclasses.replace(_ENC, velocity="filtered")),
    ("UR5, ideal", "ur5", RealArmSettings()),
    ("UR5 at its URDF's torque limits", "ur5", RealArmSettings(torque_limit=1.0)),
    ("UR5 at a quarter of them", "ur5", RealArmSettings(torque_limit=0.25)),
)  # fmt: skip
"""(row label, arm, effects) of each row."""
CONTROLLERS = ("smc", "usosmo", "sta", "ctc")
SLIDING = CONTROLLERS[:3]
"""The sliding-mode laws (the computed-torque PD is the baseline)."""
KEYS = ("rms_error_joint", "torque_tv_per_s", "chatter_amplitude")


def runs(arm: str, effects: RealArmSettings) -> dict[str, dict]:
    """The metrics of each controller on `arm` with `effects`, by controller."""
    if arm == "arm3":
        config, model = SimConfig(), None
    else:
        model = load_model(ROBOTS[arm])
        config = robot_config(ROBOTS[arm], model)
    config = dataclasses.replace(config, duration=DURATION, arm=effects)
    return {r.name: r.metrics for r in run_controllers(config, CONTROLLERS, model)}


def table(results: list[tuple[str, dict[str, dict]]]) -> str:
    """One Markdown table per metric: a row per condition, a column per controller."""
    from smc_core.figures import LABELS

    out = []
    for key in KEYS:
        out.append(f"*{METRICS[key].title}, the worst joint*\n")
        out.append("| condition | " + " | ".join(LABELS[c] for c in CONTROLLERS) + " |")
        out.append("|---" * (len(CONTROLLERS) + 1) + "|")
        for label, metrics in results:
            out.append(
                f"| {label} | " + " | ".join(f"{max(metrics[c][key]):.3g}" for c in CONTROLLERS) + " |"
            )
        out.append("")
    return "\n".join(out)


def findings(results: list[tuple[str, dict[str, dict]]]) -> str:
    """What the table shows, in sentences whose every number and direction is checked here: a
    finding the runs contradict stops the script (SystemExit) rather than being written."""
    by = {label: metrics for label, metrics in results}
    worst = lambda row, law, key: max(by[row][law][key])  # noqa: E731
    ideal, lag2, lag5 = "ideal (the letter's loop)", "motor lag τ_a = 2 ms", "motor lag τ_a = 5 ms"
    delay, both = "one period of delay", "τ_a = 2 ms and one period of delay"
    encoder = "17-bit encoder, differenced velocity"
    loop = (lag2, lag5, delay, both)
    checks = {
        "a lag alone lowers the SMC's chattering, more as it grows": all(
            worst(lag5, "smc", k) < worst(lag2, "smc", k) < worst(ideal, "smc", k)
            for k in ("chatter_amplitude", "torque_tv_per_s")
        ),
        "a delay widens it": min(worst(r, "smc", "chatter_amplitude") for r in (delay, both))
        > worst(ideal, "smc", "chatter_amplitude"),
        "the observer-fed law keeps its lead in the loop": all(
            worst(r, "smc", k) > worst(r, "usosmo", k) for r in loop for k in KEYS
        ),
        "the encoder takes its accuracy lead": worst(encoder, "usosmo", "rms_error_joint")
        > 0.5 * worst(encoder, "smc", "rms_error_joint")
        and worst(encoder, "usosmo", "torque_tv_per_s") < worst(encoder, "smc", "torque_tv_per_s"),
        "the super-twisting SMC tracks best with the encoder": worst(encoder, "sta", "rms_error_joint")
        < min(worst(encoder, law, "rms_error_joint") for law in CONTROLLERS if law != "sta"),
        "the PD tracks worst everywhere, with the smoothest torque": all(
            worst(row, "ctc", "rms_error_joint") > max(worst(row, law, "rms_error_joint") for law in SLIDING)
            and worst(row, "ctc", "torque_tv_per_s")
            < min(worst(row, law, "torque_tv_per_s") for law in SLIDING)
            for row in by
        ),
        "the UR5's limits do not bind": by["UR5 at its URDF's torque limits"] == by["UR5, ideal"],
        "a quarter of them binds the SMC only": worst("UR5 at a quarter of them", "smc", "rms_error_joint")
        > worst("UR5, ideal", "smc", "rms_error_joint")
        and by["UR5 at a quarter of them"]["usosmo"] == by["UR5, ideal"]["usosmo"],
    }  # fmt: skip
    failed = [name for name, ok in checks.items() if not ok]
    if failed:
        raise SystemExit(f"the runs contradict: {', '.join(failed)}; rewrite the findings")
    ratio = lambda key: [worst(r, "smc", key) / worst(r, "usosmo", key) for r in loop]  # noqa: E731
    chatter, error = ratio("chatter_amplitude"), ratio("rms_error_joint")
    return (
        "What it shows (each sentence checked by `scripts/real_arm_table.py` on these runs):\n\n"
        "- **A lagging motor alone smooths the SMC.** Its chattering of s and its torque variation both "
        "fall as τ_a grows: the motor is a low-pass in the loop, and the sampled switching it filters was "
        "the chattering.\n"
        "- **A delay widens the SMC's chattering**, with or without the lag: the command that arrives late "
        "overshoots before it turns.\n"
        f"- **Under the lag and the delay the USOSMO-SMC keeps its lead**: it chatters {min(chatter):.0f} "
        f"to {max(chatter):.0f} times less than the SMC and tracks {min(error):.0f} to {max(error):.0f} "
        "times better, for its switching gain ρ is small where the SMC's δ + ρ must cover the uncertainty.\n"
        "- **An encoder's differenced velocity takes its accuracy lead away**: the observer estimates δ "
        "from a velocity that jumps by a count per step, and its joint error is "
        f"{worst(encoder, 'usosmo', 'rms_error_joint') / worst(encoder, 'smc', 'rms_error_joint'):.1f} times "
        "the SMC's; its torque still varies less. The super-twisting SMC, which uses no observer, keeps its "
        "accuracy best there.\n"
        "- **The computed-torque PD tracks worst in every row**, with the smoothest torque: without a "
        "robust term, nothing answers the 30 % model error, the friction and the disturbance.\n"
        "- **The UR5's torques stay within its URDF's limits** (that row equals the ideal one); at a "
        "quarter of them the SMC's torque is clipped and it tracks worse, while the USOSMO-SMC's stays "
        "below the limit and its run is unchanged.\n"
    )


def main() -> None:
    results = []
    for label, arm, effects in CONDITIONS:
        results.append((label, runs(arm, effects)))
        print(f"ran {label}", file=sys.stderr)
    OUT.write_text(table(results) + "\n" + findings(results))


if __name__ == "__main__":
    main()
