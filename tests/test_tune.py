"""smc-sim tune: the fronts hold only non-dominated points, a front point reruns to its metrics, an
interrupted search keeps its trials, the robust score is a sweep's over the same plants."""

from __future__ import annotations

import csv
import dataclasses
import json
import re
import threading

import numpy as np
import pytest

from smc_core import ConfigError, SimConfig
from smc_core.batch import METRIC_NAMES
from smc_core.cli import main
from smc_core.sweep import run_sweep, scalar
from smc_core.tune import Trial, TuneResult, TuneSpec, pareto_mask, plants, ranges_from, run_tune, score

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


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"seed": -1}, "--seed must be >= 0 and below 2**32"),
        ({"seed": 2**70}, "--seed must be >= 0 and below 2**32"),
        ({"budget": 10**18}, "is 1000000000000000000 runs; at most 100000 are allowed"),
        (
            {"family": (("uncertainty", 0.1, 0.5),), "family_size": 10_000, "budget": 2000},
            "--budget 2000 on 10000 plants is 20000000 runs; at most 100000 are allowed",
        ),
    ],
)
def test_a_search_too_big_or_with_a_bad_seed_is_refused_before_it_runs(change, message):
    """The sweep's seed bounds and size cap hold for a search: budget x plants at most MAX_VARIANTS."""
    with pytest.raises(ConfigError, match=re.escape(message)):
        dataclasses.replace(SMALL, **change)


@pytest.mark.parametrize(
    "flags",
    [
        ["--seed", "-1"],
        ["--seed", str(2**70)],
        ["--budget", str(10**18)],
        ["--budget", str(2**70)],
        ["--robust", "10000"],
    ],
)
def test_a_bad_seed_or_size_is_one_line_and_exit_2_before_anything_runs(tmp_path, capsys, flags):
    """smc-sim tune refuses these as sweep does: one `smc-sim: error:` line, exit 2, no folder made."""
    out = tmp_path / "o"
    assert main(["tune", "--duration", "2.5", *flags, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("smc-sim: error: ") and err.count("\n") == 1, err
    assert not out.exists()


def _front_result(spec: TuneSpec, rhos: dict[str, list[float]]) -> TuneResult:
    """A finished search whose front per controller is its trials at these rho (beta 5, scores along
    a line: none dominates another)."""
    a, b = spec.objectives
    trials = [
        Trial(
            c, i, 0, {"rho": rho, "beta": 5.0}, {m: 1.0 for m in METRIC_NAMES} | {a: 1 + i, b: 9 - i}, False
        )
        for c, values in rhos.items()
        for i, rho in enumerate(values)
    ]
    return TuneResult(spec, trials, {}, True)


def test_two_searches_written_into_one_folder_at_once_leave_one_whole_set(tmp_path, monkeypatch):
    """A search writing its files while another writes into the same folder: the folder holds one
    search's set whole (front.csv names exactly the files of points/, each with its row's settings)."""
    from smc_core import settings_file, tune_files

    first = _front_result(SMALL, {"smc": [0.1, 0.2], "usosmo": [0.3]})
    second = _front_result(SMALL, {"smc": [1.1, 1.2, 1.3, 1.4], "usosmo": [1.5, 1.6, 1.7]})
    paused, second_done = threading.Event(), threading.Event()
    dumps = settings_file.dumps

    def dumps_pausing_the_first(settings):  # (the first search stops at its first point's file ...)
        if threading.current_thread() is writer and not paused.is_set():
            paused.set()
            second_done.wait(60)  # (... until the second has written its whole set)
        return dumps(settings)

    monkeypatch.setattr(settings_file, "dumps", dumps_pausing_the_first)
    robot = settings_file.RobotChoice("arm3")
    writer = threading.Thread(target=tune_files.write_search, args=(first, tmp_path, BASE, robot))
    writer.start()
    assert paused.wait(60)
    tune_files.write_search(second, tmp_path, BASE, robot)
    second_done.set()
    writer.join()
    with open(tmp_path / "front.csv") as f:
        rows = list(csv.DictReader(f))
    assert sorted(r["point"] for r in rows) == sorted(
        f"points/{p.name}" for p in (tmp_path / "points").iterdir()
    )
    for r in rows:
        point = settings_file.loads((tmp_path / r["point"]).read_text())
        assert point.config.smc.rho == pytest.approx(float(r["rho"]))
    assert {float(r["rho"]) for r in rows} == {0.1, 0.2, 0.3}  # (the first search's, written last)
    assert not list(tmp_path.glob(".smc-partial-*"))


def test_a_scheduler_lost_mid_search_is_one_line_whatever_distributed_logs(tmp_path, capsys, monkeypatch):
    """A Dask scheduler that dies mid-search (its futures cancelled, distributed's client logging its
    tracebacks on its own stderr handler): stderr is the one `smc-sim: error:` line."""
    import concurrent.futures
    import logging
    import sys
    import types

    parent, client_log = logging.getLogger("distributed"), logging.getLogger("distributed.client")
    saved = [(log, log.level, log.propagate, list(log.handlers)) for log in (parent, client_log)]
    handler = logging.StreamHandler(sys.stderr)  # (as distributed's config does on import)
    parent.addHandler(handler)
    parent.setLevel(logging.INFO)
    parent.propagate = False
    client_log.setLevel(logging.WARNING)

    class LostExecutor(concurrent.futures.Executor):
        def submit(self, fn, /, *args, **kwargs):
            try:
                raise concurrent.futures.CancelledError
            except concurrent.futures.CancelledError:
                client_log.exception("Failed to reconnect to scheduler after 10.00 seconds")
            future: concurrent.futures.Future = concurrent.futures.Future()
            future.cancel()
            future.set_running_or_notify_cancel()  # (as an executor's own: as_completed sees it)
            return future

    class Client:
        def __init__(self, address, timeout):
            logging.getLogger("distributed.core").info("connecting to %s", address)

        def get_executor(self):
            return LostExecutor()

        def close(self):
            client_log.error("closing client")

    monkeypatch.setitem(sys.modules, "distributed", types.SimpleNamespace(Client=Client))
    try:
        code = main(["tune", "--duration", "2.5", "--scheduler", "tcp://lost:8786", "--out", str(tmp_path)])
    finally:
        for log, level, propagate, handlers in saved:
            log.setLevel(level)
            log.propagate = propagate
            log.handlers[:] = handlers
    err = capsys.readouterr().err
    assert code == 2 and err == "smc-sim: error: the workers stopped answering (CancelledError)\n", err
