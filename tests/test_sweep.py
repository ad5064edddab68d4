"""smc-sim sweep: grids and Monte Carlo over the batch, their CSV and figure, local and Dask executors."""

from __future__ import annotations

import csv
import math

import pytest

from smc_core import ConfigError, SimConfig
from smc_core.cli import main
from smc_core.sweep import apply, grid, monte_carlo, parse_range, run_sweep, variants_from

BASE = SimConfig(duration=2.2, dt=2e-3)


def test_grid_and_monte_carlo_variants():
    """A 2-D grid is the outer product (first name slowest); a Monte Carlo is reproducible from its seed."""
    g = grid([("pi1", 1.0, 3.0, 3), ("pi2", 10.0, 20.0, 2)])
    assert [(v["pi1"], v["pi2"]) for v in g] == [(1, 10), (1, 20), (2, 10), (2, 20), (3, 10), (3, 20)]
    a = monte_carlo([("uncertainty", 0.0, 1.0)], 5, seed=3)
    assert a == monte_carlo([("uncertainty", 0.0, 1.0)], 5, seed=3)
    assert a != monte_carlo([("uncertainty", 0.0, 1.0)], 5, seed=4)
    assert all(0.0 <= v["uncertainty"] <= 1.0 for v in a)


def test_apply_sets_the_named_parameter():
    """apply() puts each value where its name says, and scales the initial offset."""
    cfg = apply(BASE, {"pi2": 99.0, "rho": 0.7, "uncertainty": 0.5, "offset_scale": 2.0})
    assert (cfg.observer.pi2, cfg.smc.rho, cfg.plant.uncertainty) == (99.0, 0.7, 0.5)
    assert cfg.initial_offset == pytest.approx((0.2, -0.2, 0.2))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("pi3=1:2:3", "unknown sweep parameter 'pi3'"),
        ("pi1=1:x:3", "expected numbers"),
        ("pi1", "expected NAME=LO:HI"),
        ("pi1=1:2:0", "N >= 1"),
    ],
)
def test_bad_ranges_are_refused(text, message):
    """A malformed --vary gives ConfigError saying what is wrong."""
    with pytest.raises(ConfigError, match=message):
        parse_range(text)


def test_a_negative_gain_in_a_sweep_is_refused_before_running(tmp_path):
    """A range that reaches an invalid gain fails at once, naming the field, and writes no CSV."""
    variants, _ = variants_from(["pi1=-1:1:3"], [], None, 0)
    with pytest.raises(ConfigError, match=r"ObserverGains\.pi1 must be > 0"):
        run_sweep(BASE, variants, tmp_path / "sweep.csv")
    assert not (tmp_path / "sweep.csv").exists()


def _read(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_sweep_command_writes_csv_and_figure(tmp_path):
    """`smc-sim sweep` over two parameters writes one CSV row per grid point and a PNG heatmap."""
    out = tmp_path / "sw"
    grid_flags = ["--vary", "pi1=5:15:2", "--vary", "pi2=30:90:2"]
    run_flags = ["--duration", "2.2", "--dt", "0.002", "--workers", "1", "--chunk", "3", "--out", str(out)]
    code = main(["sweep", *grid_flags, *run_flags])
    assert code == 0
    rows = _read(out / "sweep.csv")
    assert [int(r["variant"]) for r in rows] == [0, 1, 2, 3]
    assert {(float(r["pi1"]), float(r["pi2"])) for r in rows} == {(5, 30), (5, 90), (15, 30), (15, 90)}
    assert all(r["diverged"] == "False" and float(r["rms_error_joint1"]) > 0 for r in rows)
    assert (out / "sweep.png").read_bytes()[:4] == b"\x89PNG"


def test_sweep_results_do_not_depend_on_the_executor(tmp_path):
    """Local processes and Dask (a LocalCluster) give the same CSV as running in this process."""
    distributed = pytest.importorskip("distributed")
    variants = grid([("rho", 0.1, 1.0, 3), ("disturbance_scale", 0.5, 1.5, 2)])
    inline = run_sweep(BASE, variants, tmp_path / "a.csv", chunk_size=2)
    local = run_sweep(BASE, variants, tmp_path / "b.csv", chunk_size=2, workers=2)
    with (
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None
        ) as c,
        distributed.Client(c) as client,
    ):
        dask = run_sweep(BASE, variants, tmp_path / "c.csv", chunk_size=2, executor=client.get_executor())
    assert inline.complete and local.complete and dask.complete
    a = (tmp_path / "a.csv").read_text()
    assert a == (tmp_path / "b.csv").read_text() == (tmp_path / "c.csv").read_text()
    assert len(_read(tmp_path / "a.csv")) == 6


def test_interrupted_sweep_leaves_whole_rows(tmp_path, monkeypatch):
    """Ctrl-C after the first chunk leaves the partial CSV with that chunk's rows, an old CSV untouched."""
    import smc_core.sweep as sweep_module

    real = sweep_module.run_chunk
    calls = {"n": 0}

    def interrupt_second(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(sweep_module, "run_chunk", interrupt_second)
    variants = grid([("rho", 0.1, 1.0, 4)])
    (tmp_path / "s.csv").write_text("an earlier, complete sweep\n")
    result = run_sweep(BASE, variants, tmp_path / "s.csv", chunk_size=2)
    assert not result.complete
    assert (tmp_path / "s.csv").read_text() == "an earlier, complete sweep\n"
    rows = _read(tmp_path / "s.partial.csv")
    assert [int(r["variant"]) for r in rows] == [0, 1]
    assert all(not math.isnan(float(r["rms_error_joint3"])) for r in rows)


def test_a_parameter_varied_twice_is_refused():
    """--vary pi1 twice would silently drop values: ConfigError naming it."""
    with pytest.raises(ConfigError, match="repeated: pi1"):
        variants_from(["pi1=1:2:3", "pi1=3:4:2"], [], None, 0)


def test_a_sweep_too_short_for_the_metrics_is_refused(tmp_path):
    """A sweep that ends before t = 2 s would be all NaN: ConfigError, no file."""
    short = SimConfig(duration=1.0)
    with pytest.raises(ConfigError, match=r"no samples at t >= 2\.0 s"):
        run_sweep(short, grid([("rho", 0.1, 0.2, 2)]), tmp_path / "s.csv")
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize(
    "flags",
    [
        ["--vary", "rho=0.1:1:3"],
        ["--samples", "3", "--range", "uncertainty=0:1", "--range", "disturbance_scale=0:2", "--seed", "4"],
    ],
    ids=["curve", "monte-carlo"],
)
def test_one_parameter_and_monte_carlo_sweeps_draw_their_figure(tmp_path, flags):
    """A 1-parameter grid draws a curve and a Monte Carlo a histogram; both CSVs have a row per variant."""
    out = tmp_path / "sw"
    assert (
        main(["sweep", *flags, "--duration", "2.2", "--dt", "0.002", "--workers", "1", "--out", str(out)])
        == 0
    )
    assert len(_read(out / "sweep.csv")) == 3
    assert (out / "sweep.png").read_bytes()[:4] == b"\x89PNG"
    assert not (out / "sweep.partial.csv").exists()


def test_a_landscape_map_has_no_cell_outside_the_swept_range():
    """The heat map's cells end on the first and last grid values (a gain swept from 10 has no
    cell reaching down to negative values), and each inner edge lies midway between neighbours."""
    from smc_core.figures import _edges

    edges = _edges([10.0, 68.0, 126.0, 184.0])
    assert edges.tolist() == [10.0, 39.0, 97.0, 155.0, 184.0]


def test_workers_that_stop_answering_are_one_error_and_the_rows_done_stay(tmp_path):
    """An executor whose futures are cancelled after two chunks (what a Dask client gives when its
    scheduler dies: a 51-line CancelledError traceback) is one SmcError naming the partial CSV,
    which keeps the rows done."""
    from concurrent.futures import Executor, Future

    from smc_core import SmcError
    from smc_core.sweep import grid, run_sweep

    class Dying(Executor):
        def __init__(self) -> None:
            self.done = 0

        def submit(self, fn, /, *args, **kwargs):
            future: Future = Future()
            if self.done < 2:
                future.set_result(fn(*args, **kwargs))
            else:  # cancelled, as an executor cancels (waiters are told)
                future.cancel()
                future.set_running_or_notify_cancel()
            self.done += 1
            return future

    variants = grid([("rho", 0.1, 1.0, 4)])
    stopped = r"stopped answering \(CancelledError\): \d of 4 variants"
    with pytest.raises(SmcError, match=stopped) as caught:
        run_sweep(BASE, variants, tmp_path / "s.csv", chunk_size=1, executor=Dying())
    done = int(str(caught.value).split(": ")[1].split(" of ")[0])  # (as_completed's order varies)
    assert str(tmp_path / "s.partial.csv") in str(caught.value) and "\n" not in str(caught.value)
    assert len(_read(tmp_path / "s.partial.csv")) == done <= 2 and not (tmp_path / "s.csv").exists()
