"""Benchmark: where a whole `smc-sim run` spends its time, phase by phase, each in a fresh process.

    .venv/bin/python bench/bench_startup.py [--repeat 5] [--markdown docs/bench/startup.md]

A child process times, in the order smc-sim meets them: the interpreter alone, the import of
`smc_core.cli` (numpy, pinocchio), numba's start-up (its import and the laws' cached machine code,
with and without its BLAS check, which the console script skips), the IK reference, one
controller's 20 s simulation and its CSV text. The whole `smc-sim run` is timed beside them, and
the same run exiting after gc.freeze() (as the console script does: the interpreter's last
collection then skips what numba and pinocchio made) or without it.
Each row is the median of `--repeat` fresh processes, with the spread.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from report import Report, markdown_option  # (bench/report.py)

CHILD = r"""
import json, sys, time
t = time.perf_counter()
import smc_core.cli
out = {"import smc_core.cli": time.perf_counter() - t}
from smc_core import jit, laws
if sys.argv[1] == "skip":
    jit.skip_blas_check()
t = time.perf_counter()
laws.warm_up()
out["numba start-up" + (" (BLAS check skipped)" if sys.argv[1] == "skip" else "")] = time.perf_counter() - t
from smc_core import SimConfig, Simulation, make_reference, robots
spec, model = robots.resolve("arm3")
config = SimConfig(controller="smc")
t = time.perf_counter()
ref = make_reference(model, config)
out["IK reference (20 s at 1 ms)"] = time.perf_counter() - t
t = time.perf_counter()
log = Simulation(config, model, ref).run()
out["one controller's simulation"] = time.perf_counter() - t
import io
t = time.perf_counter()
log.write_csv_to(io.StringIO(), model.ee_positions(log.array("q")), model.ee_positions(ref.q))
out["its CSV (20 000 rows, end-effector positions included)"] = time.perf_counter() - t
print(json.dumps(out))
"""


EXIT = r"""
import gc, sys
from smc_core import cli, laws
jit.skip_blas_check()
how, sys.argv = sys.argv[1], ["smc-sim", "run", "--out", sys.argv[2]]
code = cli.main()
if how == "freeze":
    gc.freeze()
sys.exit(code)
"""
"""smc-sim run as the console script runs it, exiting with gc.freeze() or without it."""


def child(blas: str) -> dict[str, float]:
    done = subprocess.run([sys.executable, "-c", CHILD, blas], capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def timed(argv: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(argv, capture_output=True, check=True)
    return time.perf_counter() - start


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=5)
    markdown_option(p)
    args = p.parse_args()
    samples: dict[str, list[float]] = {}
    smc_sim = str(Path(sys.executable).with_name("smc-sim"))
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeat):
            samples.setdefault("the interpreter alone (python -c pass)", []).append(
                timed([sys.executable, "-c", "pass"])
            )
            for blas in ("check", "skip"):
                for key, value in child(blas).items():
                    if blas == "check" or "numba" in key:
                        samples.setdefault(key, []).append(value)
            samples.setdefault("the whole smc-sim run (both controllers, 4 files)", []).append(
                timed([smc_sim, "run", "--out", tmp])
            )
            for how in ("freeze", "collect"):
                key = "the same, exiting " + (
                    "after gc.freeze() (as smc-sim does)"
                    if how == "freeze"
                    else "with the interpreter's last collection"
                )
                samples.setdefault(key, []).append(timed([sys.executable, "-c", EXIT, how, tmp]))
    out = Report()
    out(f"# Where smc-sim run spends its time (median of {args.repeat} fresh processes)")
    out("| phase | median [s] | range [s] |")
    out("|---|---|---|")
    for key, values in samples.items():
        out(f"| {key} | {statistics.median(values):.2f} | {min(values):.2f}–{max(values):.2f} |")
    out.save(args.markdown)


if __name__ == "__main__":
    main()
