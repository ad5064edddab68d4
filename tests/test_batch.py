"""BatchSimulation: B variants at once, the single run's trajectory per column, divergence isolated."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

from smc_core import (
    ConfigError,
    ObserverGains,
    PlantSettings,
    SimConfig,
    Simulation,
    SmcGains,
    make_reference,
)
from smc_core.batch import METRIC_NAMES, BatchSimulation
from smc_core.external import Kick
from smc_core.metrics import summarize

BASE = SimConfig(duration=2.5)


@pytest.fixture(scope="module")
def short_reference(model):
    return make_reference(model, BASE)


VARIANTS = [
    BASE,
    dataclasses.replace(BASE, controller="smc"),
    dataclasses.replace(BASE, controller="sta", smc=SmcGains(lambda1=(10.0, 15.0, 20.0), lambda2=80.0)),
    dataclasses.replace(
        BASE,
        smc=SmcGains(beta=7.0, gamma=20.0, rho=0.5, boundary_layer=0.05),
        observer=ObserverGains(pi1=20.0, pi2=100.0, alpha=3.0),
        plant=PlantSettings(uncertainty=0.1, disturbance_scale=2.0, friction=False),
        initial_offset=(0.0, 0.05, -0.05),
    ),
    dataclasses.replace(
        BASE,
        smc=SmcGains(beta=(8.0, 10.0, 12.0), rho=(0.1, 0.3, 0.2), boundary_layer=(0.0, 0.02, 0.0)),
        observer=ObserverGains(pi1=(10.0, 12.0, 8.0), alpha=(10.0, 5.0, 11.0)),
    ),
    dataclasses.replace(BASE, kicks=(Kick(1.0, 2, 0.3), Kick(1.5, None, -0.1))),
]


def test_substeps_give_the_single_runs_trajectory(model, short_reference):
    """With 3 plant sub-steps per period too, each column follows its single run to 1e-9."""
    configs = [dataclasses.replace(c, substeps=3) for c in VARIANTS]
    batch = BatchSimulation(configs, model, short_reference, record=True)
    batch.run()
    for i, cfg in enumerate(configs):
        log = Simulation(cfg, model, short_reference).run()
        assert np.abs(np.array(batch.log["q"])[:, :, i] - log.array("q")).max() < 1e-9


def test_each_column_is_the_single_run(model, short_reference):
    """Column i of a batch follows Simulation(config i) to 1e-9, and its metrics match summarize()."""
    batch = BatchSimulation(VARIANTS, model, short_reference, record=True)
    result = batch.run()
    q_batch = np.array(batch.log["q"])
    for i, cfg in enumerate(VARIANTS):
        log = Simulation(cfg, model, short_reference).run()
        assert np.abs(q_batch[:, :, i] - log.array("q")).max() < 1e-9
        assert np.abs(np.array(batch.log["tau"])[:, :, i] - log.array("tau")).max() < 1e-6
        ee, ee_des = model.ee_positions(log.array("q")), model.ee_positions(log.array("q_des"))
        single = summarize(log.array("t"), log.array("q"), log.array("q_des"), log.array("tau"), ee, ee_des,
                           log.array("delta"), log.array("delta_hat"))  # fmt: skip
        assert set(result.metrics[i]) == set(METRIC_NAMES)  # (the chattering needs the whole signal)
        for name in METRIC_NAMES:
            assert result.metrics[i][name] == pytest.approx(single[name], rel=1e-6, abs=1e-12), name
    assert not result.diverged.any()


def test_vectorised_forward_kinematics_matches_pinocchio(model):
    """ee_positions_batch equals pinocchio's frame placement for random configurations."""
    Q = np.random.default_rng(0).uniform(-3, 3, size=(3, 40))
    assert np.abs(model.ee_positions_batch(Q) - model.ee_positions(Q.T)).max() < 1e-12


def test_a_diverging_variant_does_not_poison_the_batch(model, short_reference):
    """One variant blows up (Γ = 300 at dt = 10 ms); it is marked with a time, the other runs on unchanged."""
    base = dataclasses.replace(BASE, dt=0.01)
    ref = make_reference(model, base)
    good, wild = base, dataclasses.replace(base, smc=SmcGains(gamma=300.0))
    result = BatchSimulation([good, wild], model, ref).run()
    assert result.diverged.tolist() == [False, True]
    assert 0.0 < result.diverged_at[1] < 1.0 and np.isnan(result.diverged_at[0])
    assert np.isnan(result.metrics[1]["rms_error_joint"]).all()
    alone = BatchSimulation([good], model, ref).run()
    assert result.metrics[0]["rms_error_joint"] == alone.metrics[0]["rms_error_joint"]


def test_variants_must_share_the_time_grid(model, short_reference):
    """A batch refuses variants with different dt (they could not step together)."""
    with pytest.raises(ConfigError, match="variant 1 has another dt than variant 0"):
        BatchSimulation([BASE, dataclasses.replace(BASE, dt=2e-3)], model, short_reference)


def test_the_batch_laws_warm_up_in_a_fresh_process():
    """batch_laws.warm_up() alone (as a worker calls it, before any law was looked up) loads them."""
    code = "from smc_core import batch_laws as b; b.warm_up(); print(type(b.accumulate).__name__)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "CPUDispatcher"
