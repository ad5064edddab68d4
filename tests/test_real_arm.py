"""The real arm's effects (smc_core.real_arm): each off is the ideal loop to the bit, and each on
does what it says, as the log's measured signals and applied torque show."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from smc_core import ConfigError, SimConfig, Simulation
from smc_core.batch import BatchSimulation
from smc_core.real_arm import RealArmSettings

SHORT = SimConfig(duration=1.0)


def _run(model, reference, controller="smc", **arm):
    config = dataclasses.replace(SHORT, controller=controller, arm=RealArmSettings(**arm))
    return Simulation(config, model, reference).run()


@pytest.fixture(scope="module")
def reference(model):
    from smc_core import make_reference

    return make_reference(model, SHORT)


@pytest.fixture(scope="module")
def ideal(model, reference):
    return _run(model, reference)


def test_every_effect_off_is_the_ideal_loop_to_the_bit(model, reference, ideal):
    """Settings that switch no effect on (a filter cut-off, a seed) leave the run as it was."""
    log = _run(model, reference, velocity_cutoff=7.0, noise_seed=3.0)
    assert not log.real and np.array_equal(log.matrix(), ideal.matrix())


def test_an_actuator_lag_going_to_zero_gives_the_ideal_run(model, reference, ideal):
    errors = [
        np.abs(_run(model, reference, actuator_lag=lag).array("q") - ideal.array("q")).max()
        for lag in (1e-3, 1e-4, 1e-5)
    ]
    assert errors[0] > errors[1] > errors[2] and errors[2] < 0.05 * errors[0], errors


def test_a_lag_smooths_the_applied_torque_while_the_command_switches(model, reference):
    log = _run(model, reference, actuator_lag=5e-3)
    tau, applied = log.array("tau"), log.array("tau_applied")
    variation = lambda x: np.abs(np.diff(x[500:], axis=0)).sum()  # noqa: E731
    assert variation(applied) < 0.3 * variation(tau)


def test_the_applied_torque_never_exceeds_the_limit(model, reference):
    limit = 0.1 * model.effort_limits  # (the letter's torques reach about 100 N m: this clips)
    log = _run(model, reference, torque_limit=0.1)
    applied = log.array("tau_applied")
    assert np.all(np.abs(applied) <= limit + 1e-12)
    assert np.any(np.isclose(np.abs(applied), limit)) and np.abs(log.array("tau")).max() > limit.max()


@pytest.mark.parametrize("k", [1, 3])
def test_a_delay_of_k_periods_shifts_the_command_by_k(model, reference, k):
    log = _run(model, reference, delay=float(k))
    tau, applied = log.array("tau"), log.array("tau_applied")
    assert np.array_equal(applied[k:], tau[:-k])
    assert np.array_equal(applied[:k], np.repeat(tau[:1], k, axis=0))  # the first command until then


def test_encoder_positions_lie_on_its_grid(model, reference):
    log = _run(model, reference, encoder_bits=12.0)
    counts = log.array("q_meas") / (2 * math.pi / 2**12)
    assert np.allclose(counts, np.round(counts), atol=1e-9)
    assert np.abs(log.array("q_meas") - log.array("q")).max() <= math.pi / 2**12 + 1e-12


def test_the_same_seed_gives_the_same_noise_and_another_seed_other_noise(model, reference):
    a = _run(model, reference, position_noise=1e-4, noise_seed=1.0)
    b = _run(model, reference, position_noise=1e-4, noise_seed=1.0)
    c = _run(model, reference, position_noise=1e-4, noise_seed=2.0)
    assert np.array_equal(a.matrix(), b.matrix()) and not np.array_equal(a.array("q_meas"), c.array("q_meas"))
    noise = a.array("q_meas") - a.array("q")
    assert 0.7e-4 < noise.std() < 1.3e-4


def test_a_differenced_velocity_is_the_measured_positions_difference(model, reference):
    log = _run(model, reference, encoder_bits=16.0, velocity="difference")
    q, v = log.array("q_meas"), log.array("dq_meas")
    assert np.allclose(v[1:], np.diff(q, axis=0) / SHORT.dt, rtol=0, atol=1e-9)
    filtered = _run(model, reference, encoder_bits=16.0, velocity="filtered", velocity_cutoff=50.0)
    rough = lambda x: np.abs(np.diff(x[100:], axis=0)).mean()  # noqa: E731
    assert rough(filtered.array("dq_meas")) < 0.5 * rough(v)


def test_the_batch_runs_the_real_arm_as_the_single_run_does(model, reference):
    """Variants with other lags, delays and noise in one batch match their single runs."""
    arms = [
        RealArmSettings(),
        RealArmSettings(actuator_lag=2e-3, delay=2.0),
        RealArmSettings(position_noise=5e-5, encoder_bits=14.0, velocity="filtered", torque_limit=0.2),
    ]
    configs = [dataclasses.replace(SHORT, controller="usosmo", arm=arm) for arm in arms]
    batch = BatchSimulation(configs, model, reference, record=True)
    while batch.k < SHORT.steps:
        batch.step()
    for i, config in enumerate(configs):
        single = Simulation(config, model, reference).run()
        assert np.allclose(np.stack(batch.log["q"])[:, :, i], single.array("q"), rtol=0, atol=1e-12), i


def test_the_csv_keeps_the_truth_beside_the_measurement(model, reference):
    log = _run(model, reference, encoder_bits=10.0, actuator_lag=1e-3)
    header = log.csv_header()
    for block in ("q_meas", "dq_meas", "tau_applied"):
        assert all(f"{block}{j + 1}" in header for j in range(model.n))
    assert "q_meas1" not in _run(model, reference).csv_header()


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [("delay", 1.5, "whole number"), ("delay", 100.0, "at most"), ("actuator_lag", -1.0, ">= 0")],
)
def test_a_bad_real_arm_setting_is_refused_by_name(field, value, message):
    with pytest.raises(ConfigError, match=f"RealArmSettings.{field}.*{message}"):
        RealArmSettings(**{field: value})


def test_a_delay_changed_during_a_run_takes_effect_at_once(model, reference):
    """Shortened from 3 periods to 1 mid-run (a slider), the command is 1 period late from then on."""
    config = dataclasses.replace(SHORT, controller="smc", arm=RealArmSettings(delay=3.0))
    sim = Simulation(config, model, reference)
    sim.advance(100)
    sim.configure(dataclasses.replace(config, arm=RealArmSettings(delay=1.0)))
    sim.advance(100)
    tau, applied = sim.log.array("tau"), sim.log.array("tau_applied")
    assert np.array_equal(applied[97:100], tau[94:97]) and np.array_equal(applied[101:], tau[100:-1])


def test_a_real_arm_run_reads_back_as_a_recording_with_its_measured_signals(tmp_path):
    """smc-sim run on the real arm, read back (as Open recording and --open do): the measured
    signals and the applied torque are the run's, to the bit; its log resumes in a Simulation."""
    from smc_core.cli import main
    from smc_core.recording import read_recording

    out = tmp_path / "run"
    flags = ["--actuator-lag", "0.002", "--delay", "1", "--encoder-bits", "14", "--velocity", "filtered"]
    assert main(["run", "--duration", "1", *flags, "--out", str(out)]) == 0
    recording = read_recording(out)
    config = recording.settings.config
    for name, log in recording.logs.items():
        run = Simulation(dataclasses.replace(config, controller=name)).run()
        for block in ("q_meas", "dq_meas", "tau_applied", "q", "tau"):
            assert np.array_equal(log.array(block), run.array(block)), (name, block)
        sim = Simulation(dataclasses.replace(config, controller=name))
        sim.adopt(log)  # (a replayed recording goes on from its end)
        assert sim.log.real and len(sim.log) == len(log) - 1
