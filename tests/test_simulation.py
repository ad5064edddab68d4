"""The closed loop: fused step against the vectorised laws, determinism, divergence, the letter's claims."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from smc_core import (
    ConfigError,
    ObserverGains,
    PlantSettings,
    SimConfig,
    Simulation,
    SimulationDiverged,
    SmcGains,
    commanded_acceleration,
    make_reference,
    observer_step,
    run_controllers,
    true_acceleration,
)
from smc_core.controllers import switching_gain


@pytest.fixture(scope="module", params=["arm3", "ur5"])
def arm_case(request, model, default_reference):
    """(model, base config, reference): the letter's arm, and a 6-joint arm."""
    if request.param == "arm3":
        return model, SimConfig(), default_reference
    from smc_core.robots import get, load_model, robot_config

    spec = get(request.param)
    ur5 = load_model(spec)
    cfg = dataclasses.replace(robot_config(spec, ur5), duration=0.5)
    return ur5, cfg, make_reference(ur5, cfg)


@pytest.mark.parametrize("controller", ["smc", "usosmo"])
@pytest.mark.parametrize("substeps", [1, 3])
def test_step_equals_the_composition_of_the_vectorised_laws(arm_case, controller, substeps):
    """Fifty steps of a run equal controller -> plant sub-steps -> observer composed step by step
    from the public functions (the run sequences the same laws, and logs what they saw)."""
    model, base, ref = arm_case
    n = model.n
    # Per-joint gains, with the boundary layer on every other joint, exercise every branch.
    gains = SmcGains(
        beta=tuple(10.0 - j for j in range(n)), boundary_layer=tuple(0.05 * (j % 2) for j in range(n))
    )
    observer = ObserverGains(pi1=tuple(10.0 + j for j in range(n)))
    cfg = dataclasses.replace(base, controller=controller, substeps=substeps, smc=gains, observer=observer)
    sim = Simulation(cfg, model, ref)
    q = ref.q[0] + np.array(cfg.initial_offset)
    v = np.zeros(n)
    x2, dh = np.zeros(n), np.zeros(n)
    waves = cfg.plant.disturbance.waves(np.arange(50 * substeps) * cfg.dt / substeps)
    for k in range(50):
        used = dh if controller == "usosmo" else None
        a_cmd, s = commanded_acceleration(
            q, v, (ref.q[k], ref.v[k], ref.a[k]), used, cfg.smc, switching_gain(controller, cfg.smc)
        )
        tau = model.rnea(q, v, a_cmd)
        q1, v1 = q.copy(), v.copy()
        h = cfg.dt / substeps
        for i in range(substeps):
            v1 = v1 + h * true_acceleration(model, tau, q1, v1, waves[k * substeps + i], cfg.plant)
            q1 = q1 + h * v1
        delta = (v1 - v) / cfg.dt - a_cmd
        x2, dh_next = observer_step(x2, dh, v, a_cmd, cfg.observer, cfg.dt)
        sim.step()
        row = sim.log.tail(1)
        assert row["tau"][0] == pytest.approx(tau, rel=1e-12, abs=1e-9)
        assert row["delta"][0] == pytest.approx(delta, rel=1e-9, abs=1e-7)
        assert row["delta_hat"][0] == pytest.approx(dh, abs=1e-12)
        assert row["s"][0] == pytest.approx(s, abs=1e-12)
        q, v, dh = q1, v1, dh_next
    assert sim.q == pytest.approx(q, abs=1e-12)
    assert sim.v == pytest.approx(v, abs=1e-10)


def test_same_settings_give_the_same_log(model, default_reference):
    """Nothing is random: two runs of one config log identical numbers."""
    cfg = SimConfig(duration=1.0)
    a = Simulation(cfg, model, default_reference).run()
    b = Simulation(cfg, model, default_reference).run()
    for name in ("t", "q", "tau", "delta", "delta_hat", "s"):
        assert np.array_equal(a.array(name), b.array(name))


def test_reset_starts_over(model, default_reference):
    """After reset the simulation is at t = 0 with an empty log, and re-runs identically."""
    sim = Simulation(SimConfig(duration=0.5), model, default_reference)
    first = sim.run().array("q").copy()
    sim.reset()
    assert sim.t == 0.0 and len(sim.log) == 0
    assert np.array_equal(sim.run().array("q"), first)


def test_divergence_is_reported_with_time_and_joint(model, default_reference):
    """A loop that blows up (no feedback, 30x disturbance) raises SimulationDiverged and stays stopped."""
    cfg = SimConfig(
        controller="smc",
        duration=5.0,
        max_speed=20.0,
        smc=SmcGains(beta=1e-3, gamma=0.0, rho=0.0, delta_bound=0.0),
        plant=PlantSettings(disturbance_scale=30.0),
    )
    sim = Simulation(cfg, model, default_reference)
    with pytest.raises(SimulationDiverged, match=r"SMC diverged at t = \d+\.\d+ s: joint \d reached") as info:
        sim.run()
    err = info.value
    assert 0.0 < err.t < 5.0 and abs(err.value) >= 20.0 and err.joint in (0, 1, 2)
    logged = len(sim.log)
    assert np.isfinite(sim.log.array("q")).all()
    with pytest.raises(SimulationDiverged):
        sim.step()
    assert len(sim.log) == logged


def test_configure_changes_gains_between_steps(model, default_reference):
    """configure() takes new gains at once; it refuses to change the time grid."""
    sim = Simulation(SimConfig(duration=1.0), model, default_reference)
    for _ in range(10):
        sim.step()
    sim.configure(dataclasses.replace(sim.config, observer=ObserverGains(pi1=20.0)))
    assert sim.config.observer.pi1 == 20.0
    with pytest.raises(ConfigError, match="dt change only with a new Simulation"):
        sim.configure(dataclasses.replace(sim.config, dt=2e-3))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"dt": 0.0}, r"SimConfig.dt must be > 0, got 0.0"),
        ({"dt": -1e-3}, r"SimConfig.dt must be > 0"),
        ({"duration": float("inf")}, r"SimConfig.duration must be finite"),
        ({"substeps": 0}, r"SimConfig.substeps must be an integer >= 1, got 0"),
        ({"controller": "pid"}, r"SimConfig.controller must be one of smc, usosmo, sta, ctc, got 'pid'"),
        ({"dt": 2.0, "duration": 1.0}, r"dt \(2.0 s\) is longer than the run"),
    ],
)
def test_bad_settings_are_refused(kwargs, message):
    """SimConfig validates itself and says which field is wrong."""
    with pytest.raises(ConfigError, match=message):
        SimConfig(**kwargs)


@pytest.fixture(scope="module")
def letter_runs(model):
    """Both controllers at the letter's defaults, 20 s at dt = 1 ms."""
    return {r.name: r for r in run_controllers(SimConfig(), model=model)}


def test_observer_smc_has_ten_times_smaller_error_on_every_joint(letter_runs):
    """The letter's Figs. 4-5: USOSMO-SMC's steady RMS joint error is >= 10x below SMC's, joint by joint."""
    smc = np.array(letter_runs["smc"].metrics["rms_error_joint"])
    usosmo = np.array(letter_runs["usosmo"].metrics["rms_error_joint"])
    assert (usosmo * 10 <= smc).all()
    assert (smc > 1e-5).all() and (smc < 5e-3).all()  # docs/letter.md §6: SMC near 1e-4 .. 5e-4 rad


def test_observer_smc_chatters_ten_times_less(letter_runs):
    """The letter's Fig. 6: USOSMO-SMC's torque total variation is >= 10x lower on every joint."""
    smc = np.array(letter_runs["smc"].metrics["torque_tv_per_s"])
    usosmo = np.array(letter_runs["usosmo"].metrics["torque_tv_per_s"])
    assert (usosmo * 10 <= smc).all()


def test_observer_estimates_delta_accurately(letter_runs):
    """The letter's Fig. 2: RMS(delta - delta_hat) is below 2 % of max |delta| on every joint."""
    r = letter_runs["usosmo"]
    err = np.array(r.metrics["rms_estimation_error"])
    peak = np.abs(r.log.array("delta")).max(axis=0)
    assert (err < 0.02 * peak).all()


def test_both_controllers_track_the_path(letter_runs):
    """The letter's Fig. 3: both keep the end-effector within 2 mm of the path after 2 s."""
    for r in letter_runs.values():
        assert max(r.metrics["rms_error_cartesian"]) < 2e-3


@pytest.mark.parametrize(("n", "B"), [(1, 1), (2, 5), (7, 3)])
def test_the_laws_take_any_joint_count_and_batch(n, B):
    """The compiled control law gives eq. (9)/(12) written out in numpy for every joint and variant,
    whatever n and B (one code for the single run and the batch)."""
    from smc_core import laws

    rng = np.random.default_rng(n * 10 + B)
    state = rng.normal(size=(laws.STATE_ROWS, n, B))
    state[laws.NU] = 0.0
    ref = rng.normal(size=(3, 4, n))
    beta, gamma, K = rng.uniform(1, 5, size=(3, n, B))
    width = np.where(rng.random((n, B)) < 0.5, 0.0, 0.3)
    uses = np.array([float(b % 2) for b in range(B)])
    params = laws.params_for(
        n, B, beta=beta, gamma=gamma, width=width, K=K, uses=np.broadcast_to(uses, (n, B))
    )
    work = np.zeros((laws.WORK_ROWS, n, B))
    laws.measure(np.zeros(n), state, params, work)  # (ideal: the law reads the true state)
    laws.control(2, ref, state, params, work)
    q_des, v_des, a_des = (ref[i, 2][:, None] for i in range(3))
    e_dot = state[laws.V] - v_des
    s = e_dot + beta * (state[laws.Q] - q_des)
    sw = np.where(width > 0, np.clip(s / np.where(width > 0, width, 1), -1, 1), np.sign(s))
    a = a_des - beta * e_dot - gamma * s - K * sw - uses * state[laws.DH]
    assert np.allclose(work[laws.S], s, rtol=1e-14) and np.allclose(work[laws.A], a, rtol=1e-13)


def test_the_compiled_laws_refuse_wrong_shapes_in_words():
    """The compiled code checks no bounds itself: a mis-shaped array is a ValueError, not a crash."""
    from smc_core import laws

    state, params, work = (
        np.zeros((laws.STATE_ROWS, 3, 1)),
        laws.params_for(3),
        np.zeros((laws.WORK_ROWS, 3, 1)),
    )
    with pytest.raises(ValueError, match="1 \\+ 10n"):
        laws.observe(state, params, work, 1e-3, 0.0, np.zeros(7))
    with pytest.raises(ValueError, match="same"):
        laws.control(0, np.zeros((3, 5, 3)), state, laws.params_for(2), work)
    with pytest.raises(ValueError, match="reference"):
        laws.control(5, np.zeros((3, 5, 3)), state, params, work)
