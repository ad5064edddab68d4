"""Gain landscapes: many variants of the letter's run, as a grid or a Monte Carlo sample.

A sweep is a list of variants (parameter values applied to a base SimConfig), cut into chunks;
each chunk is one BatchSimulation, run through any `concurrent.futures.Executor`: local processes
by default, or Dask's (`distributed.Client(address).get_executor()`). Rows reach a partial CSV as
chunks finish, so an interrupted sweep leaves every finished row; a finished sweep writes the CSV
whole, in variant order. rms_estimation_error is reported for the SMC too: there it is the error of
the observer that runs beside the loop without feeding it.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import io
import math
import threading
from collections.abc import Callable, Generator, Iterable, Sequence
from concurrent.futures import CancelledError, Executor, Future, ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import NamedTuple

import numpy as np

from . import batch_laws
from ._files import write_atomic
from .batch import METRIC_NAMES, BatchSimulation
from .errors import ConfigError, SmcError, WorkersLost
from .experiment import reference_while_warming
from .metrics import STEADY_STATE_FROM
from .model import RobotModel
from .param import Param
from .parameters import NUMBERS, Parameter, set_parameters
from .reference import Reference
from .simulation import SimConfig, make_reference
from .workers import exit_with_parent

OFFSET_SCALE = Parameter(
    "offset_scale",
    "offset",
    Param("×φ₀", "", "scale of the initial offset φ₀ (the letter's: (0.1, −0.1, 0.1) rad)", 0.0, 2.0),
    1.0,
)
"""The one sweep parameter that is not a settings field: it scales SimConfig.initial_offset."""

PARAMETERS: dict[str, Parameter] = {**NUMBERS, OFFSET_SCALE.name: OFFSET_SCALE}
"""Every parameter a sweep can vary, by name: each numeric setting (`parameters.NUMBERS`) and the
initial offset's scale."""


def apply(base: SimConfig, values: dict[str, float]) -> SimConfig:
    """base with `values` ({name: value}) set; raises ConfigError for an unknown name or a bad value."""
    unknown = [name for name in values if name not in PARAMETERS]
    if unknown:
        raise ConfigError(f"unknown sweep parameter {unknown[0]!r}; choose from {', '.join(PARAMETERS)}")
    cfg = base
    if OFFSET_SCALE.name in values:
        scale = values[OFFSET_SCALE.name]
        cfg = dataclasses.replace(cfg, initial_offset=tuple(scale * x for x in base.initial_offset))
    return set_parameters(cfg, {k: float(v) for k, v in values.items() if k != OFFSET_SCALE.name})


def parse_range(text: str) -> tuple[str, float, float, int | None]:
    """NAME=LO:HI[:N] -> (name, lo, hi, n or None); ConfigError if malformed."""
    name, sep, spec = text.partition("=")
    parts = spec.split(":")
    if not sep or len(parts) not in (2, 3):
        raise ConfigError(f"expected NAME=LO:HI or NAME=LO:HI:N, got {text!r}")
    if name not in PARAMETERS:
        raise ConfigError(f"unknown sweep parameter {name!r}; choose from {', '.join(PARAMETERS)}")
    try:
        lo, hi = float(parts[0]), float(parts[1])
        n = int(parts[2]) if len(parts) == 3 else None
    except ValueError:
        raise ConfigError(f"expected numbers in {text!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi)) or (n is not None and n < 1):
        raise ConfigError(f"bad range {text!r}: LO and HI must be finite and N >= 1")
    if hi < lo:  # (numpy's uniform raised "high - low < 0")
        raise ConfigError(f"bad range {text!r}: LO must not be above HI (write {name}={parts[1]}:{parts[0]})")
    return name, lo, hi, n


def _distinct(names: list[str]) -> None:
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ConfigError(f"each parameter can be varied once; repeated: {', '.join(repeated)}")


MAX_CHUNK = 256
"""Most variants in one batch by default: past some hundred, a run-step costs no less (bench_batch)
and a bigger chunk only delays the partial CSV and a cancel."""


def chunk_for(variants: int, workers: int) -> int:
    """The default chunk: the variants shared evenly between the workers (one chunk each where that
    is at most MAX_CHUNK), so that no worker waits for another's last small chunk."""
    per_worker = math.ceil(variants / max(1, workers))
    rounds = math.ceil(per_worker / MAX_CHUNK)
    return max(1, math.ceil(per_worker / rounds))


MAX_VARIANTS = 100_000
"""Most runs in one command: a sweep's variants, a search's candidates times its plants (each keeps
a row of metrics; a million would not fit in memory, and would run for days)."""


def check_size(runs: int, what: str) -> None:
    """ConfigError if `what` (its words for the message: "the grid has 9 variants") is more than
    MAX_VARIANTS runs."""
    if runs > MAX_VARIANTS:
        raise ConfigError(f"{what}; at most {MAX_VARIANTS} are allowed")


SEEDS = 2**32
"""Seeds are 0 to 2**32 - 1: numpy's MT19937, which optuna's samplers seed, takes no other."""


def check_seed(seed: int) -> None:
    """ConfigError unless 0 <= seed < SEEDS (a sweep's Monte Carlo and a search take the same)."""
    if not 0 <= seed < SEEDS:
        raise ConfigError(f"--seed must be >= 0 and below 2**32 ({SEEDS}), got {seed}")


def grid(ranges: Sequence[tuple[str, float, float, int]]) -> list[dict[str, float]]:
    """The full grid over one or two (name, lo, hi, n) ranges, first name varying slowest."""
    if not 1 <= len(ranges) <= 2:
        raise ConfigError("a grid sweep varies one or two parameters")
    _distinct([r[0] for r in ranges])
    for name, _, _, n in ranges:
        if n < 1:
            raise ConfigError(f"{name}: a grid needs N >= 1 points, got {n}")
    total = math.prod(n for *_, n in ranges)
    check_size(total, f"the grid has {total} variants")
    axes = [np.linspace(lo, hi, n) if n > 1 else np.array([lo]) for _, lo, hi, n in ranges]
    names = [r[0] for r in ranges]
    if len(axes) == 1:
        return [{names[0]: float(a)} for a in axes[0]]
    return [{names[0]: float(a), names[1]: float(b)} for a in axes[0] for b in axes[1]]


def monte_carlo(
    ranges: Sequence[tuple[str, float, float]], samples: int, seed: int
) -> list[dict[str, float]]:
    """`samples` variants drawn uniformly in the ranges, reproducibly from `seed`."""
    if samples < 1:
        raise ConfigError(f"--samples must be >= 1, got {samples}")
    check_size(samples, f"--samples {samples} variants")
    check_seed(seed)
    _distinct([r[0] for r in ranges])
    rng = np.random.default_rng(seed)
    draws = {name: rng.uniform(lo, hi, samples) for name, lo, hi in ranges}
    return [{name: float(d[i]) for name, d in draws.items()} for i in range(samples)]


def _flatten(metrics: dict[str, list[float]]) -> dict[str, float]:
    out = {}
    for name in METRIC_NAMES:
        for j, value in enumerate(metrics[name]):
            out[f"{name}{j + 1}"] = value
    return out


def run_chunk(
    urdf: str, ee_frame: str, configs: list[SimConfig], reference: Reference, start: int, threads: int = 1
) -> list[dict]:
    """Simulate one chunk of variants (indices start, start+1, ...) and return their CSV rows.

    A module-level function taking only picklable arguments, so that any executor can run it.
    """
    model = RobotModel(urdf, ee_frame=ee_frame)
    result = BatchSimulation(configs, model, reference, threads=threads).run()
    rows = []
    for i, metrics in enumerate(result.metrics):
        rows.append(
            {
                "variant": start + i,
                **_flatten(metrics),
                "diverged": bool(result.diverged[i]),
                "diverged_at": float(result.diverged_at[i]),
            }
        )
    return rows


def chunk_results(
    model: RobotModel,
    reference: Reference,
    chunks: Sequence[tuple[int, list[SimConfig]]],
    executor: Executor | None = None,
    meanwhile: Callable[[], object] | None = None,
) -> Generator[list[dict], None, None]:
    """Each chunk's rows (`run_chunk`; chunks are (first variant's index, configs)) as it finishes:
    in this process without an executor, else on it, in the order they finish. `meanwhile` is
    called once the chunks are given to the executor. Closed early (wrap it in
    `contextlib.closing`), it cancels the chunks not started. Raises WorkersLost."""
    spec = (str(model.path), model.ee_frame)
    if executor is None:
        for start, chunk in chunks:
            yield run_chunk(*spec, chunk, reference, start)
        return
    futures: list[Future] = [
        executor.submit(run_chunk, *spec, chunk, reference, start) for start, chunk in chunks
    ]
    if meanwhile is not None:
        meanwhile()
    try:
        for fut in as_completed(futures):
            try:
                result = fut.result()
            except (CancelledError, OSError) as exc:  # (Dask: a scheduler that died)
                raise WorkersLost(f"the workers stopped answering ({type(exc).__name__})") from None
            yield result
    finally:
        for fut in futures:
            fut.cancel()


class _Cancelled(Exception):
    """The caller set the sweep's cancel event."""


class Sweep(NamedTuple):
    """A finished (or interrupted) sweep."""

    variants: list[dict[str, float]]
    """The parameter values of each variant."""
    rows: list[dict]
    """CSV rows (parameters, metrics, divergence), in variant order."""
    complete: bool
    """False if it was interrupted."""


def run_sweep(
    base: SimConfig,
    variants: list[dict[str, float]],
    out_csv: Path,
    *,
    model: RobotModel | None = None,
    executor: Executor | None = None,
    workers: int = 1,
    chunk_size: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    cancel: threading.Event | None = None,
    meanwhile: Callable[[], object] | None = None,
) -> Sweep:
    """Run every variant and write `out_csv`; rows appear in `<stem>.partial.csv` as chunks finish.

    Without an executor, chunks run in `workers` local processes (in this process if workers == 1);
    chunk_size defaults to `chunk_for` then.
    When all are done, `out_csv` is written whole (in variant order) and the partial file removed.
    KeyboardInterrupt (or setting `cancel`, checked as each chunk ends) cancels what has not started,
    leaves the partial file with every finished row (and an earlier `out_csv` untouched), and
    returns with complete=False. Workers started here end when this process ends. `meanwhile` is
    called once the chunks are given to the workers (say, to import what the caller draws with).
    """
    if base.duration <= STEADY_STATE_FROM:
        raise ConfigError(
            f"the run has no samples at t >= {STEADY_STATE_FROM} s, where steady-state metrics start "
            f"(duration {base.duration:g} s)"
        )
    model = model if model is not None else RobotModel()
    configs = [apply(base, v) for v in variants]  # validates every variant before anything runs
    own_executor = executor is None and workers > 1
    if own_executor:  # the workers fork below with the loaded laws
        reference = reference_while_warming(model, base)
        batch_laws.warm_up()
    else:
        reference = make_reference(model, base)
    names = list(variants[0]) if variants else []
    header = ["variant", *names]
    for m in METRIC_NAMES:
        count = 3 if m == "rms_error_cartesian" else model.n
        header += [f"{m}{j + 1}" for j in range(count)]
    header += ["diverged", "diverged_at"]
    if chunk_size is None:  # (an executor's workers are not known here: chunks of 64 then)
        chunk_size = chunk_for(len(configs), workers) if executor is None else 64
    chunks = [(start, configs[start : start + chunk_size]) for start in range(0, len(configs), chunk_size)]
    rows: list[dict] = []
    out_csv = Path(out_csv)
    if own_executor:
        executor = ProcessPoolExecutor(max_workers=workers, initializer=exit_with_parent)
    complete = False
    partial = out_csv.with_name(out_csv.stem + ".partial.csv")
    with open(partial, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=header)
        writer.writeheader()
        f.flush()

        def emit(chunk_rows: list[dict]) -> None:
            for r in chunk_rows:
                r.update(variants[r["variant"]])
            buf = io.StringIO()
            csv.DictWriter(buf, fieldnames=header).writerows(chunk_rows)
            f.write(buf.getvalue())  # one write per chunk: a partial file ends on a whole row
            f.flush()
            rows.extend(chunk_rows)
            if progress is not None:
                progress(len(rows), len(configs))

        try:
            if cancel is not None and cancel.is_set():
                raise _Cancelled
            with contextlib.closing(chunk_results(model, reference, chunks, executor, meanwhile)) as done:
                for result in done:
                    emit(result)
                    if cancel is not None and cancel.is_set():
                        raise _Cancelled
            complete = True
        except WorkersLost as exc:
            raise SmcError(f"{exc}: {len(rows)} of {len(configs)} variants are in {partial}") from None
        except (KeyboardInterrupt, _Cancelled):
            complete = False
        finally:
            if own_executor and executor is not None:
                executor.shutdown(wait=complete, cancel_futures=True)
    rows.sort(key=lambda r: r["variant"])
    if complete:
        buf = io.StringIO()
        writer = csv.DictWriter(buf, fieldnames=header)
        writer.writeheader()
        writer.writerows(rows)
        write_atomic(out_csv, buf.getvalue())
        partial.unlink(missing_ok=True)
    return Sweep(variants, rows, complete)


def scalar(row: dict, metric: str) -> float:
    """The largest of a row's per-joint (or per-axis) values of `metric` (NaN if it diverged)."""
    values = [v for k, v in row.items() if k.startswith(metric) and k[len(metric) :].isdigit()]
    if not values:
        raise ConfigError(f"unknown metric {metric!r}; choose from {', '.join(METRIC_NAMES)}")
    return float(max(values)) if not any(math.isnan(v) for v in values) else math.nan


def check_metric(metric: str) -> None:
    """ConfigError unless `metric` is one of METRIC_NAMES."""
    if metric not in METRIC_NAMES:
        raise ConfigError(f"unknown metric {metric!r}; choose from {', '.join(METRIC_NAMES)}")


def variants_from(
    vary: Iterable[str], ranges: Iterable[str], samples: int | None, seed: int
) -> tuple[list[dict[str, float]], str]:
    """Variants from command-line specs: a grid (--vary) or a Monte Carlo (--samples, --range)."""
    vary, ranges = list(vary), list(ranges)
    if samples is None:
        if not vary:
            raise ConfigError(
                "give --vary NAME=LO:HI:N (once or twice) or --samples N with --range NAME=LO:HI"
            )
        if ranges:
            raise ConfigError("--range is for a Monte Carlo (--samples); a grid takes only --vary")
        parsed = [parse_range(v) for v in vary]
        points = [(name, lo, hi, n) for name, lo, hi, n in parsed if n is not None]
        if len(points) < len(parsed):
            raise ConfigError("--vary needs NAME=LO:HI:N (the number of points)")
        return grid(points), "grid"
    if vary:
        raise ConfigError("use --vary for a grid or --samples with --range for a Monte Carlo, not both")
    if not ranges:
        raise ConfigError("--samples needs at least one --range NAME=LO:HI")
    parsed = [parse_range(r) for r in ranges]
    with_n = [r for r in ranges if r.count(":") == 2]
    if with_n:
        raise ConfigError(f"--range takes NAME=LO:HI (no number of points): {', '.join(with_n)}")
    return monte_carlo([(name, lo, hi) for name, lo, hi, _ in parsed], samples, seed), "monte-carlo"
