"""Tuning as a trade-off: each controller's front of two metrics, found by NSGA-II.

Every sliding-mode design trades tracking error against chattering. `run_tune` searches, for each
controller, the settings named in `TuneSpec.ranges` with optuna's NSGA-II sampler through its
ask/tell interface: each generation (a population per controller) is asked at once, simulated as
batches (`sweep.chunk_results`: local processes or a Dask cluster), then told. The trials that no
other trial of the same controller beats on both metrics are its front.

Robust mode (`family_size` > 0): each candidate runs on the same `family_size` plants, drawn once
from `family` (model error, disturbance scale, friction, the real arm's effects) by the seed, and
is scored by the mean or the worst case of each metric over them; a candidate that diverges on one
plant has no score. The letter's own settings (Table 1, or the arm's defaults) are scored the same
way, beside the search, so that a figure can mark them. A metric is the worst joint's
(`sweep.scalar`), over t >= 2 s (`metrics.STEADY_STATE_FROM`).

Determinism: the same spec, base and seed give the same trials in the same order. The budget is
the number of candidates scored in all, shared evenly by the controllers; `on_generation` receives
the trials after each generation, and a KeyboardInterrupt (or `cancel`) ends the search after the
generation running, keeping every trial scored.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import threading
import warnings
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor
from typing import NamedTuple

import numpy as np

from . import batch_laws
from .batch import METRIC_NAMES
from .controllers import LETTERS_PAIR, REGISTRY
from .errors import ConfigError
from .experiment import reference_while_warming
from .metrics import STEADY_STATE_FROM
from .model import RobotModel
from .simulation import SimConfig, make_reference
from .sweep import (
    PARAMETERS,
    SEEDS,
    apply,
    check_seed,
    check_size,
    chunk_for,
    chunk_results,
    monte_carlo,
    parse_range,
    scalar,
)
from .workers import exit_with_parent

OBJECTIVES = ("rms_error_joint", "torque_tv_per_s")
"""What a search minimises by default: tracking error against the torque's variation (chattering)."""
DEFAULT_RANGES = ("beta=1:40", "gamma=1:60", "rho=0:5")
"""What it varies by default: the surface's slope, the reaching gain and the switching gain, which
every sliding law reads, from a tenth of the letter's to several times them."""
DEFAULT_FAMILY = ("uncertainty=0.15:0.45", "disturbance_scale=0.5:1.5")
"""The robust mode's plants by default: the letter's 30 % model error +-15 points, its disturbance
at half to 1.5 times its size."""
SCORES = ("mean", "worst")


@dataclasses.dataclass(frozen=True)
class TuneSpec:
    """What a search varies, minimises and spends."""

    controllers: tuple[str, ...] = LETTERS_PAIR
    """Registered controllers, each searched on its own."""
    ranges: tuple[tuple[str, float, float], ...] = ()
    """(setting, low, high) for each setting varied (sweep parameter names; SI units, as the flags)."""
    objectives: tuple[str, str] = OBJECTIVES
    """The two metrics minimised (`batch.METRIC_NAMES`)."""
    budget: int = 2000
    """Candidates scored in all, shared evenly by the controllers; each runs on every plant, and
    budget x plants is at most `sweep.MAX_VARIANTS` runs."""
    population: int = 50
    """Candidates per generation and controller (NSGA-II's population)."""
    seed: int = 0
    """Seeds the sampler and the robust mode's plants: 0 to 2**32 - 1 (`sweep.check_seed`)."""
    family: tuple[tuple[str, float, float], ...] = ()
    """The robust mode's plant settings, drawn uniformly in (setting, low, high)."""
    family_size: int = 0
    """Plants each candidate runs on (0: the base plant only)."""
    score: str = "mean"
    """How the robust mode scores a candidate over its plants: "mean" or "worst"."""

    def __post_init__(self) -> None:
        unknown = [c for c in self.controllers if c not in REGISTRY]
        if not self.controllers or unknown:
            raise ConfigError(
                f"unknown controller {unknown[0] if unknown else ''!r}; choose from {', '.join(REGISTRY)}"
            )
        if not self.ranges:
            raise ConfigError("give at least one --tune NAME=LO:HI")
        for name, lo, hi in (*self.ranges, *self.family):
            if name not in PARAMETERS:
                raise ConfigError(f"unknown setting {name!r}; choose from {', '.join(PARAMETERS)}")
            if not (math.isfinite(lo) and math.isfinite(hi)) or hi < lo:
                raise ConfigError(f"bad range {name}={lo:g}:{hi:g}: LO and HI finite, LO <= HI")
        tuned = {name for name, _, _ in self.ranges}
        both = tuned & {name for name, _, _ in self.family}
        if both:
            raise ConfigError(f"{sorted(both)[0]} is both tuned and drawn for the plants")
        if len(tuned) < len(self.ranges):
            raise ConfigError("each setting can be tuned once")
        if len(self.objectives) != 2 or self.objectives[0] == self.objectives[1]:
            raise ConfigError("a search minimises two different metrics")
        for m in self.objectives:
            if m not in METRIC_NAMES:
                raise ConfigError(f"unknown metric {m!r}; choose from {', '.join(METRIC_NAMES)}")
        if self.budget < len(self.controllers):
            raise ConfigError(f"--budget {self.budget}: at least one candidate per controller")
        if self.population < 2:
            raise ConfigError(f"--population must be >= 2, got {self.population}")
        if self.family_size < 0 or (self.family_size and not self.family):
            raise ConfigError("--robust N needs N >= 0 and at least one --family NAME=LO:HI")
        on = f" on {self.family_size} plants" if self.family_size else ""
        runs = self.budget * max(1, self.family_size)
        check_size(runs, f"--budget {self.budget}{on} is {runs} runs")
        check_seed(self.seed)
        if self.score not in SCORES:
            raise ConfigError(f"--score is one of {', '.join(SCORES)}, got {self.score!r}")


def ranges_from(texts: Sequence[str]) -> tuple[tuple[str, float, float], ...]:
    """NAME=LO:HI texts (as the flags give them, each flag one or several, comma-separated:
    "rho=0:5,pi1=1:50") as (name, lo, hi); ConfigError if malformed."""
    out = []
    for text in (part.strip() for flag in texts for part in flag.split(",")):
        name, lo, hi, n = parse_range(text)
        if n is not None:
            raise ConfigError(f"{text!r}: a search takes NAME=LO:HI (no number of points)")
        out.append((name, lo, hi))
    return tuple(out)


class Trial(NamedTuple):
    """One candidate, scored."""

    controller: str
    number: int
    """Its order among its controller's trials (from 0); -1 for the letter's point."""
    generation: int
    values: dict[str, float]
    """The settings tried, by name."""
    scores: dict[str, float]
    """Each metric of `METRIC_NAMES`, worst joint, aggregated over the plants (NaN if diverged)."""
    diverged: bool

    def objective(self, spec: TuneSpec) -> tuple[float, float]:
        """Its two objectives' scores."""
        return (self.scores[spec.objectives[0]], self.scores[spec.objectives[1]])


class TuneResult(NamedTuple):
    """What a search found (or had found when it was interrupted)."""

    spec: TuneSpec
    trials: list[Trial]
    """Every candidate scored, by controller then number."""
    letter: dict[str, Trial]
    """The letter's settings scored the same way, per controller."""
    complete: bool

    def fronts(self) -> dict[str, list[Trial]]:
        """Each controller's non-dominated trials, by the first objective, each setting once (the
        search proposes a candidate again at times: its repeat, scored the same, is not another
        point of the front)."""
        out = {}
        for c in self.spec.controllers:
            mine = [t for t in self.trials if t.controller == c and not t.diverged]
            mask = pareto_mask(np.array([t.objective(self.spec) for t in mine]).reshape(-1, 2))
            front, seen = [], set()
            for t in sorted((t for t, keep in zip(mine, mask) if keep), key=lambda t: t.objective(self.spec)):
                key = tuple(sorted(t.values.items()))
                if key not in seen:
                    seen.add(key)
                    front.append(t)
            out[c] = front
        return out


def pareto_mask(points: np.ndarray) -> np.ndarray:
    """(N, 2) points to minimise -> (N,) bool: the points no other point dominates (no worse in both
    and better in one). Equal points are all kept."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    keep = np.ones(len(points), dtype=bool)
    for i, p in enumerate(points):
        no_worse = np.all(points <= p, axis=1)
        better = np.any(points < p, axis=1)
        if np.any(no_worse & better):
            keep[i] = False
    return keep


def dominated_share(front: Sequence[tuple[float, float]], by: Sequence[tuple[float, float]]) -> float:
    """The share of `front`'s points that some point of `by` dominates (NaN for an empty front)."""
    if not len(front):
        return math.nan
    b = np.asarray(by, dtype=float).reshape(-1, 2)
    count = 0
    for p in np.asarray(front, dtype=float).reshape(-1, 2):
        if len(b) and np.any(np.all(b <= p, axis=1) & np.any(b < p, axis=1)):
            count += 1
    return count / len(front)


def plants(spec: TuneSpec) -> list[dict[str, float]]:
    """The robust mode's plant settings (one {} for the base plant alone), drawn from the seed."""
    if not spec.family_size:
        return [{}]
    return monte_carlo(spec.family, spec.family_size, spec.seed)


def score(rows: Sequence[dict], how: str) -> tuple[dict[str, float], bool]:
    """One candidate's scores from its plants' sweep rows: per metric the mean or the worst
    (largest) over the plants of its worst joint; all NaN, and True, if a plant diverged."""
    if any(r["diverged"] for r in rows):
        return {m: math.nan for m in METRIC_NAMES}, True
    agg = np.mean if how == "mean" else np.max
    return {m: float(agg([scalar(r, m) for r in rows])) for m in METRIC_NAMES}, False


def run_tune(
    base: SimConfig,
    spec: TuneSpec,
    *,
    model: RobotModel | None = None,
    executor: Executor | None = None,
    workers: int = 1,
    on_generation: Callable[[TuneResult, int, int], None] | None = None,
    cancel: threading.Event | None = None,
) -> TuneResult:
    """Search each controller's front (see the module's docstring). `on_generation(result, done,
    budget)` is called after each generation. Workers started here end with the search."""
    import optuna  # (0.4 s to import: only for a search)
    from optuna.distributions import BaseDistribution, FloatDistribution
    from optuna.trial import TrialState

    if base.duration <= STEADY_STATE_FROM:
        raise ConfigError(f"a search needs runs longer than {STEADY_STATE_FROM:g} s, where the metrics start")
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    model = model if model is not None else RobotModel()
    family = plants(spec)
    for values in family:  # every plant and both ends of every range valid before anything runs
        apply(base, values)
    for end in (0, 1):
        apply(base, {name: (lo, hi)[end] for name, lo, hi in spec.ranges})
    own = executor is None and workers > 1
    if own:
        reference = reference_while_warming(model, base)
        batch_laws.warm_up()
        executor = ProcessPoolExecutor(max_workers=workers, initializer=exit_with_parent)
    else:
        reference = make_reference(model, base)
    distributions: dict[str, BaseDistribution] = {
        name: FloatDistribution(lo, hi) for name, lo, hi in spec.ranges
    }
    studies = {}
    for i, c in enumerate(spec.controllers):
        with warnings.catch_warnings():  # (optuna flags its multi-objective sampler as experimental)
            warnings.simplefilter("ignore")
            # (seed + i for the i-th controller, wrapped into numpy's seeds: the same below 2**32 - i)
            seed = (spec.seed + i) % SEEDS
            sampler = optuna.samplers.NSGAIISampler(population_size=spec.population, seed=seed)
        studies[c] = optuna.create_study(directions=["minimize", "minimize"], sampler=sampler)
    share = {c: spec.budget // len(spec.controllers) for c in spec.controllers}
    for c in spec.controllers[: spec.budget % len(spec.controllers)]:
        share[c] += 1

    def evaluate(points: list[tuple[str, dict[str, float]]]) -> list[tuple[dict[str, float], bool]]:
        configs = [
            apply(dataclasses.replace(base, controller=c), {**values, **plant})
            for c, values in points
            for plant in family
        ]
        size = chunk_for(len(configs), workers) if executor is None or own else 64
        chunks = [(s, configs[s : s + size]) for s in range(0, len(configs), size)]
        rows: list[dict] = []
        with contextlib.closing(chunk_results(model, reference, chunks, executor)) as done:
            for chunk in done:
                rows.extend(chunk)
        rows.sort(key=lambda r: r["variant"])
        m = len(family)
        return [score(rows[i * m : (i + 1) * m], spec.score) for i in range(len(points))]

    trials: list[Trial] = []
    letter: dict[str, Trial] = {}
    complete = False
    try:
        # The letter's point: the base settings as they are (their largest joint's value, for a table).
        shown = {name: float(np.max(PARAMETERS[name].get(base))) for name, _, _ in spec.ranges}
        for c, (scores, bad) in zip(spec.controllers, evaluate([(c, {}) for c in spec.controllers])):
            letter[c] = Trial(c, -1, -1, shown, scores, bad)
        generation = 0
        while any(len(studies[c].trials) < share[c] for c in spec.controllers):
            if cancel is not None and cancel.is_set():
                raise KeyboardInterrupt
            asked = []
            for c in spec.controllers:
                for _ in range(min(spec.population, share[c] - len(studies[c].trials))):
                    asked.append((c, studies[c].ask(distributions)))
            results = evaluate([(c, dict(t.params)) for c, t in asked])
            for (c, t), (scores, bad) in zip(asked, results):
                if bad:
                    studies[c].tell(t, state=TrialState.FAIL)
                else:
                    studies[c].tell(t, [scores[spec.objectives[0]], scores[spec.objectives[1]]])
                trials.append(Trial(c, t.number, generation, dict(t.params), scores, bad))
            generation += 1
            if on_generation is not None:
                on_generation(_result(spec, trials, letter, False), len(trials), spec.budget)
        complete = True
    except KeyboardInterrupt:
        complete = False
    finally:
        if own and executor is not None:
            executor.shutdown(wait=complete, cancel_futures=True)
    return _result(spec, trials, letter, complete)


def _result(spec: TuneSpec, trials: list[Trial], letter: dict[str, Trial], complete: bool) -> TuneResult:
    order = {c: i for i, c in enumerate(spec.controllers)}
    ordered = sorted(trials, key=lambda t: (order[t.controller], t.number))
    return TuneResult(spec, ordered, dict(letter), complete)
