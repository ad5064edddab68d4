"""Benchmark: the letter's 20 s run per controller, against a straightforward numpy loop.

    .venv/bin/python bench/bench_core.py [--repeat 3] [--baseline SRC ...]

Reports real-time factor (simulated seconds per wall second) and microseconds per control step for
smc_core's Simulation (ideal, and with every effect of the real arm on) and for a plain loop that
builds H with crba and solves a linear system each step (what one writes first). Both run the same
laws on the same reference; the script checks that they agree. Then the cost at dt = 0.1 ms.
Timing excludes the reference (IK), reported separately.

Last, the whole `smc-sim run` process as a user runs it (interpreter start, import, IK, both
simulations, metrics and the files), median of `--repeat` runs; with `--baseline SRC` (the `src/`
folder of another checkout, say an earlier commit's) the same command from that tree is timed in
turn with ours, so that both see the same machine load.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
import pinocchio as pin
from report import Report, markdown_option  # (bench/report.py)

from smc_core import RobotModel, SimConfig, Simulation, make_reference
from smc_core.controllers import switching_gain
from smc_core.real_arm import RealArmSettings

EVERY_EFFECT = RealArmSettings(
    actuator_lag=0.002,
    torque_limit=1.0,
    delay=1.0,
    encoder_bits=17.0,
    position_noise=1e-5,
    velocity="filtered",
)
"""The real arm with each effect on, at the docs' sizes (docs/real-arm.md)."""

out = Report()


def straightforward_run(model: RobotModel, cfg: SimConfig, ref) -> np.ndarray:
    """The textbook loop: numpy arrays, H from crba, a linear solve for the true acceleration, and
    the laws in numpy as one writes them first (a baseline, and an independent check of `laws`)."""
    m, d = model.model, model.data
    q = ref.q[0] + np.array(cfg.initial_offset)
    v = np.zeros(model.n)
    x2, dh = np.zeros(model.n), np.zeros(model.n)
    pl = cfg.plant
    dist = pl.disturbance
    A, w, c = np.array(dist.amplitudes), np.array(dist.frequencies), np.array(dist.position_gains)
    K = switching_gain(cfg.controller, cfg.smc)
    uses = cfg.controller == "usosmo"
    g, o = cfg.smc, cfg.observer
    qs = np.empty((cfg.steps, model.n))
    for k in range(cfg.steps):
        t = k * cfg.dt
        qs[k] = q
        H = pin.crba(m, d, q)
        H = np.triu(H) + np.triu(H, 1).T
        nle = pin.nonLinearEffects(m, d, q, v)
        e_dot = v - ref.v[k]
        s = e_dot + g.beta * (q - ref.q[k])
        a_cmd = ref.a[k] - g.beta * e_dot - g.gamma * s - K * np.sign(s) - (dh if uses else 0.0)
        tau = H @ a_cmd + nle
        tau_d = pl.disturbance_scale * (A @ np.sin(w * t) + c * np.sign(q) * np.abs(q) ** dist.exponent)
        f_r = pl.coulomb * np.sign(v) + pl.viscous * v
        a = np.linalg.solve((1 + pl.uncertainty) * H, tau - f_r - tau_d - (1 + pl.uncertainty) * nle)
        eps = v - x2
        mag, sgn = np.abs(eps), np.sign(eps)
        x2 = x2 + cfg.dt * (a_cmd + dh + o.pi1 * sgn * np.sqrt(mag) * (1 + o.alpha * mag))
        dh = dh + cfg.dt * o.pi2 * sgn * (0.5 + mag * (2 * o.alpha + 1.5 * o.alpha**2 * mag))
        v = v + cfg.dt * a
        q = q + cfg.dt * v
    return qs


def best_of(fn, repeat: int) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - start)
    return best, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=3, help="best of N runs (default: 3)")
    ap.add_argument(
        "--baseline",
        action="append",
        default=[],
        metavar="SRC",
        help="time smc-sim run from this src/ too (repeatable)",
    )
    markdown_option(ap)
    args = ap.parse_args()
    model = RobotModel()
    out(
        f"# smc_core benchmark ({platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, pinocchio {pin.__version__}, numpy {np.__version__})\n"
    )
    rows = []
    for dt in (1e-3, 1e-4):
        base = SimConfig(dt=dt)
        start = time.perf_counter()
        ref = make_reference(model, base)
        ik_s = time.perf_counter() - start
        out(
            f"reference (IK) for 20 s at dt = {dt * 1e3:g} ms: {ik_s:.2f} s, "
            f"{ik_s / base.steps * 1e6:.1f} us/sample"
        )
        for name in ("smc", "usosmo"):
            cfg = dataclasses.replace(base, controller=name)
            ours, log = best_of(lambda cfg=cfg, ref=ref: Simulation(cfg, model, ref).run(), args.repeat)
            rows.append((name, dt, "smc_core.Simulation", cfg.steps, ours))
            real = dataclasses.replace(cfg, arm=EVERY_EFFECT)  # the real arm's every effect on
            wall, _ = best_of(lambda cfg=real, ref=ref: Simulation(cfg, model, ref).run(), args.repeat)
            rows.append((name, dt, "smc_core.Simulation, every real-arm effect on", cfg.steps, wall))
            if dt == 1e-3:
                plain, qs = best_of(lambda cfg=cfg, ref=ref: straightforward_run(model, cfg, ref), 1)
                gap = np.abs(qs - log.array("q")).max()
                assert gap < 1e-8, f"the two loops disagree by {gap:.2e} rad"
                rows.append((name, dt, "straightforward (crba + solve)", cfg.steps, plain))
    out("\n| controller | dt | loop | steps | wall [s] | us/step | real-time factor |")
    out("|---|---|---|---|---|---|---|")
    for name, dt, loop, steps, wall in rows:
        out(
            f"| {name} | {dt * 1e3:g} ms | {loop} | {steps} | {wall:.3f} | {wall / steps * 1e6:.1f} "
            f"| {20.0 / wall:.1f}x |"
        )
    by = {(n, d, lp): w for n, d, lp, _, w in rows}
    for name in ("smc", "usosmo"):
        ratio = by[(name, 1e-3, "straightforward (crba + solve)")] / by[(name, 1e-3, "smc_core.Simulation")]
        out(f"\n{name}: smc_core is {ratio:.1f}x faster than the straightforward loop at dt = 1 ms")
    whole_process(max(args.repeat, 5), args.baseline)
    out.save(args.markdown)


def _time_run(pythonpath: str | None, out: str) -> float:
    env = dict(os.environ)
    if pythonpath is not None:
        env["PYTHONPATH"] = pythonpath
    start = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "smc_core.cli", "run", "--out", out],
        env=env,
        check=True,
        stdout=subprocess.DEVNULL,
    )
    return time.perf_counter() - start


def whole_process(repeat: int, baselines: list[str]) -> None:
    """`smc-sim run` (the letter's 20 s, both controllers) as a whole process, median of `repeat`;
    each baseline tree is timed in turn with ours, so that all see the same machine load."""
    ours: list[float] = []
    theirs: dict[str, list[float]] = {b: [] for b in baselines}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeat):
            ours.append(_time_run(None, f"{tmp}/ours"))
            for i, b in enumerate(baselines):
                theirs[b].append(_time_run(b, f"{tmp}/theirs{i}"))
    out("\n| `smc-sim run` (20 s, both controllers, whole process) | median [s] | min [s] |")
    out("|---|---|---|")
    out(f"| this tree | {statistics.median(ours):.2f} | {min(ours):.2f} |")
    for b, times in theirs.items():
        out(f"| {b} | {statistics.median(times):.2f} | {min(times):.2f} |")
    for b, times in theirs.items():
        ratio = statistics.median(times) / statistics.median(ours)
        out(f"this tree is {ratio:.2f}x quicker than {b} (medians)")


if __name__ == "__main__":
    main()
