"""smc-sim tune: the fronts hold only non-dominated points, a front point reruns to its metrics, an
interrupted search keeps its trials, the robust score is a sweep's over the same plants."""

from __future__ import annotations

import csv
import dataclasses
import json
import threading

import numpy as np
import pytest

from smc_core import ConfigError, SimConfig
from smc_core.cli import main
from smc_core.sweep import run_sweep, scalar
from smc_core.tune import TuneSpec, pareto_mask, plants, ranges_from, run_tune, score

BASE = SimConfig(duration=2.4, dt=2e-3)
SMALL = TuneSpec(ranges=(("rho", 0.0, 3.0), ("beta", 2.0, 30.0)), budget=24, population=6, seed=1)


def _dominated(p, others) -> bool:
    return any(q[0] <= p[0] and q[1] <= p[1] and (q[0] < p[0] or q[1] < p[1]) for q in others)


def test_pareto_mask_keeps_exactly_the_points_nothing_beats():
    """Against the definition, on random points with ties: kept iff no point is no worse in both
    objectives and better in one."""
    rng = np.random.default_rng(0)
    pts = np.round(rng.uniform(0, 1, (200, 2)), 1)  # (rounded: many ties and duplicates)
    mask = pareto_mask(pts)
    for p, keep in zip(pts, mask):
        assert keep == (not _dominated(p, pts))
    assert mask.any()


def test_a_candidate_proposed_twice_is_one_point_of_its_front():
    """The search proposes a candidate again at times; scored the same, its repeat is not another
    front point (the status counted 13 where the menu listed 9)."""
    from smc_core.tune import Trial, TuneResult

    a, b = SMALL.objectives

    def trial(number: int, values: dict, x: float, y: float) -> Trial:
        return Trial("smc", number, 0, values, {a: x, b: y}, False)

    trials = [
        trial(0, {"rho": 1.0, "beta": 2.0}, 1.0, 5.0),
        trial(1, {"rho": 1.0, "beta": 2.0}, 1.0, 5.0),  # (proposed again)
        trial(2, {"rho": 2.0, "beta": 9.0}, 1.0, 5.0),  # (another setting that ties: a point of its own)
        trial(3, {"rho": 0.5, "beta": 4.0}, 2.0, 1.0),
        trial(4, {"rho": 3.0, "beta": 4.0}, 3.0, 6.0),  # (dominated)
    ]
    front = TuneResult(SMALL, trials, {}, True).fronts()["smc"]
    assert [t.number for t in front] == [0, 2, 3]


def test_each_front_holds_only_non_dominated_trials_and_beats_the_rest():
    """Every front point is beaten by no trial of its controller; every other trial by a front point."""
    result = run_tune(BASE, SMALL)
    assert result.complete and len(result.trials) == SMALL.budget
    for c, front in result.fronts().items():
        mine = [t.objective(SMALL) for t in result.trials if t.controller == c and not t.diverged]
        pts = [t.objective(SMALL) for t in front]
        assert front and all(not _dominated(p, mine) for p in pts)
        assert all(p in pts or _dominated(p, pts) for p in mine)
        values = [t.values["rho"] for t in result.trials if t.controller == c]
        assert all(0.0 <= v <= 3.0 for v in values) and len(set(values)) > 1  # (sampled in its range)


def test_a_front_point_reruns_to_its_metrics_and_the_same_flags_give_the_same_files(tmp_path):
    """points/<file> run by `smc-sim run --config` gives front.csv's metrics; a second search with
    the same flags writes the same files, byte for byte."""
    flags = ["tune", "--duration", "2.4", "--dt", "0.002", "--budget", "16", "--population", "4"]
    flags += ["--tune", "rho=0:2", "--tune", "gamma=2:30", "--workers", "1"]
    assert main([*flags, "--out", str(tmp_path / "a")]) == 0
    assert main([*flags, "--out", str(tmp_path / "b")]) == 0
    for name in ("trials.csv", "front.csv", "summary.json"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name
    assert (tmp_path / "a" / "front.png").stat().st_size > 10_000
    with open(tmp_path / "a" / "front.csv") as f:
        row = next(r for r in csv.DictReader(f) if r["controller"] == "usosmo")
    assert main(["run", "--config", str(tmp_path / "a" / row["point"]), "--out", str(tmp_path / "run")]) == 0
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())["usosmo"]
    for name in ("rms_error_joint", "torque_tv_per_s"):
        assert max(metrics[name]) == pytest.approx(float(row[name]), rel=1e-6), name
    summary = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert set(summary["controllers"]) == {"smc", "usosmo"} and summary["complete"]


def test_an_interrupted_search_keeps_the_trials_done(tmp_path):
    """Cancelled after its first generation, the search returns that generation's trials, told
    apart as incomplete; the CLI's generation hook had written them to trials.csv."""
    from smc_core import tune_files

    cancel = threading.Event()
    seen = []

    def generation_done(result, done, budget):
        tune_files.write_trials(result, tmp_path)
        seen.append(done)
        cancel.set()

    result = run_tune(BASE, SMALL, on_generation=generation_done, cancel=cancel)
    assert not result.complete and seen == [2 * SMALL.population]
    assert len(result.trials) == 2 * SMALL.population
    with open(tmp_path / "trials.csv") as f:
        rows = [r for r in csv.DictReader(f) if r["trial"] != "-1"]
    assert len(rows) == len(result.trials)
    assert {float(r["rho"]) for r in rows} == {t.values["rho"] for t in result.trials}


def test_the_robust_score_is_a_sweep_over_the_same_plants(tmp_path):
    """A robust candidate's score (mean, and worst) equals the same aggregate of a sweep of its
    settings over the family's plants."""
    spec = dataclasses.replace(
        SMALL,
        controllers=("usosmo",),
        budget=3,
        population=3,
        family=ranges_from(["uncertainty=0.1:0.5", "disturbance_scale=0.5:1.5"]),
        family_size=4,
    )
    for how in ("mean", "worst"):
        result = run_tune(BASE, dataclasses.replace(spec, score=how))
        trial = result.trials[0]
        base = dataclasses.replace(BASE, controller="usosmo")
        variants = [{**trial.values, **plant} for plant in plants(spec)]
        assert len(variants) == 4 and len({v["uncertainty"] for v in variants}) == 4
        rows = run_sweep(base, variants, tmp_path / f"{how}.csv").rows
        expected, bad = score(rows, how)
        assert not bad
        for m in ("rms_error_joint", "torque_tv_per_s"):
            assert trial.scores[m] == pytest.approx(expected[m], rel=1e-12)
        worst = max(scalar(r, "rms_error_joint") for r in rows)
        assert (trial.scores["rms_error_joint"] == pytest.approx(worst)) == (how == "worst")


def test_tuned_ranges_come_as_repeated_flags_or_comma_separated():
    """--tune rho=0:5,pi1=1:50 is --tune rho=0:5 --tune pi1=1:50."""
    both = (("rho", 0.0, 5.0), ("pi1", 1.0, 50.0))
    assert ranges_from(["rho=0:5,pi1=1:50"]) == ranges_from(["rho=0:5", "pi1=1:50"]) == both
    with pytest.raises(ConfigError, match="no number of points"):
        ranges_from(["rho=0:5:3"])


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"ranges": (("nope", 0.0, 1.0),)}, "unknown setting 'nope'"),
        ({"ranges": ()}, "at least one --tune"),
        ({"budget": 1}, "at least one candidate per controller"),
        ({"objectives": ("rms_error_joint", "rms_error_joint")}, "two different metrics"),
        ({"family_size": 3}, "--family"),
        ({"ranges": (("rho", 2.0, 1.0),)}, "LO <= HI"),
    ],
)
def test_a_bad_search_is_refused_in_words(change, message):
    """Each mistake is one ConfigError naming it, before anything runs."""
    with pytest.raises(ConfigError, match=message):
        dataclasses.replace(SMALL, **change)


def test_a_negative_gain_in_the_tuned_range_is_one_line_and_exit_2(tmp_path, capsys):
    """The CLI turns a range reaching a bad gain into `smc-sim: error: ...` and exit code 2."""
    code = main(["tune", "--tune", "beta=-1:1", "--budget", "4", "--population", "2", "--out", str(tmp_path)])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("smc-sim: error:") and "beta" in err[0]


def test_the_trials_do_not_depend_on_where_the_batches_run():
    """In this process, on two local workers and on Dask (a LocalCluster): the same trials."""
    distributed = pytest.importorskip("distributed")
    spec = dataclasses.replace(SMALL, budget=12)
    inline = run_tune(BASE, spec)
    local = run_tune(BASE, spec, workers=2)
    with (
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None
        ) as c,
        distributed.Client(c) as client,
    ):
        dask = run_tune(BASE, spec, executor=client.get_executor())
    assert inline.trials == local.trials == dask.trials and len(inline.trials) == 12
