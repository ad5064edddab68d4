"""Kicks and pushes: external torques on the true plant that delta sees and delta_hat must catch."""

import dataclasses

import numpy as np
import pytest

from smc_core import ConfigError, SimConfig, Simulation
from smc_core.external import Kick, Push, parse_kick

BASE = SimConfig(duration=4.0)


@pytest.fixture(scope="module")
def kicked(model, default_reference):
    """The letter's run with a 0.5 N m s kick on joint 2 at t = 2 s."""
    cfg = dataclasses.replace(BASE, kicks=(Kick(2.0, 2, 0.5),))
    return Simulation(cfg, model, default_reference).run()


def test_a_kick_is_logged_as_an_impulse_over_one_step(kicked):
    tau_ext = kicked.array("tau_ext")
    assert tau_ext[2000, 1] == pytest.approx(0.5 / 1e-3)
    assert np.count_nonzero(tau_ext) == 1


def test_delta_shows_the_kick_as_the_true_plants_response(kicked, model):
    """delta jumps by the true plant's acceleration under the impulse, ((1 + u) H)^-1 tau_ext."""
    k, d = 2000, kicked.array("delta")
    expected = np.linalg.solve(1.3 * model.inertia(kicked.array("q")[k]), kicked.array("tau_ext")[k])
    seen = d[k] - 0.5 * (d[k - 1] + d[k + 1])
    assert np.allclose(seen, expected, rtol=0.02, atol=0.1), (seen, expected)


def test_the_observer_catches_up_within_0_2_s_of_a_kick(kicked):
    """|delta - delta_hat| leaves its band at the kick and is back within 1.5x its pre-kick
    maximum 0.2 s later, for good (to the end of the run)."""
    err = np.abs(kicked.array("delta") - kicked.array("delta_hat"))
    before = err[1500:2000].max(axis=0)
    assert (err[2000:2100].max(axis=0) > 3 * before).any()
    assert (err[2200:].max(axis=0) < 1.5 * before).all(), (err[2200:].max(axis=0), before)


def test_a_held_push_is_caught_by_the_observer(model, default_reference):
    """A spring pulling the end effector 5 cm up: delta_hat converges to the new delta."""
    sim = Simulation(BASE, model, default_reference)
    sim.advance(2000)
    target = model.ee_position(sim.q) + np.array([0.0, 0.0, 0.05])
    sim.push = Push(tuple(target), stiffness=200.0, mass=5.0)
    sim.advance(2000)
    tau_ext = sim.log.array("tau_ext")
    assert np.abs(tau_ext[3000:]).min() > 1.0  # it keeps pulling
    err = np.abs(sim.log.array("delta") - sim.log.array("delta_hat"))
    assert (err[2500:].max(axis=0) < 1.5 * err[1500:2000].max(axis=0)).all()
    assert np.linalg.norm(sim.push_force) > 1.0


@pytest.mark.parametrize("at", [317, 4096 + 1111])
def test_resuming_from_a_logged_step_repeats_the_run_to_the_bit(model, default_reference, at):
    """Back to a step before or after the first packed block of the log, with kicks on either
    side of it: the run from there is the forgotten one, to the bit."""
    kicks = (Kick(0.2, 1, 0.3), Kick(4.0, None, -0.2), Kick(5.5, 3, 0.1))
    cfg = dataclasses.replace(BASE, controller="sta", kicks=kicks, duration=6.0)
    sim = Simulation(cfg, model, default_reference)
    sim.advance(5800)
    whole = sim.log.matrix().copy()
    sim.resume_from(at)
    assert len(sim.log) == at and sim.t == pytest.approx(at * 1e-3)
    sim.advance(5800 - at)
    assert np.array_equal(sim.log.matrix(), whole)


@pytest.mark.parametrize(
    ("text", "message"),
    [("5:2", "T:JOINT:IMPULSE"), ("x:1:1", "numbers"), ("1:0:1", "from 1"), ("1:1:1e9", "within")],
)
def test_bad_kicks_are_refused_in_words(text, message):
    with pytest.raises(ConfigError, match=message):
        parse_kick(text)


def test_a_kick_beyond_the_arm_or_the_run_is_refused(model, default_reference):
    for kick, message in ((Kick(1.0, 4, 1.0), "3 joints"), (Kick(9.0, 1, 1.0), "ends at 4")):
        with pytest.raises(ConfigError, match=message):
            Simulation(dataclasses.replace(BASE, kicks=(kick,)), model, default_reference)
