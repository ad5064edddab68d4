"""The true plant: the letter's disturbance, friction and model error (docs/letter.md §1)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from smc_core import (
    ConfigError,
    Disturbance,
    PlantSettings,
    effective_torque,
    friction_torque,
    true_acceleration,
)


def test_disturbance_is_the_letters_formula():
    """tau_d at t = 1.3 s, q = (0.5, -0.2, 0.1) equals the letter's three rows, term by term."""
    t, q = 1.3, np.array([0.5, -0.2, 0.1])
    d = Disturbance()
    spow = lambda x: math.copysign(abs(x) ** 0.8, x)  # noqa: E731
    s2, s05, s13, s1 = math.sin(2 * t), math.sin(t / 2), math.sin(t / 3), math.sin(t)
    expected = [
        6 * s2 + 4 * s05 + 2 * s1 + 3 * spow(0.5),
        5 * s2 + 1 * s05 + 2 * s1 + 2 * spow(-0.2),
        7 * s2 + 3 * s13 + 2 * s1 + 3 * spow(0.1),
    ]
    wave = d.waves(np.array([t]))[0]
    settings = PlantSettings(uncertainty=0.0, friction=False)
    tau_d = -effective_torque(np.zeros(3), q, np.zeros(3), wave, settings)
    assert tau_d == pytest.approx(expected, rel=1e-12)
    scaled = PlantSettings(uncertainty=0.0, friction=False, disturbance_scale=2.5)
    assert -effective_torque(np.zeros(3), q, np.zeros(3), wave, scaled) == pytest.approx(
        2.5 * np.array(expected)
    )


def test_friction_is_coulomb_plus_viscous():
    """f_r(v) = 0.01 sign(v) + 2 v per joint, and zero when friction is off."""
    v = np.array([-1.5, 0.0, 0.25])
    assert friction_torque(v, PlantSettings()) == pytest.approx([-3.01, 0.0, 0.51])
    assert friction_torque(v, PlantSettings(friction=False)) == pytest.approx([0.0, 0.0, 0.0])


def test_true_plant_is_heavier_by_one_plus_u(model):
    """Without friction and disturbance, the true robot (u = 0.3) needs 1.3x the nominal torque."""
    q, v, a = np.array([0.2, 0.7, -0.3]), np.array([0.3, -0.2, 0.5]), np.array([1.0, -2.0, 0.5])
    tau_true = 1.3 * model.rnea(q, v, a)
    settings = PlantSettings(uncertainty=0.3, disturbance_scale=0.0, friction=False)
    assert true_acceleration(model, tau_true, q, v, np.zeros(3), settings) == pytest.approx(a, abs=1e-9)


def test_negative_uncertainty_is_refused():
    """u < 0 would make the true robot lighter than physics allows here: ConfigError."""
    with pytest.raises(ConfigError, match=r"PlantSettings.uncertainty must be >= 0, got -0.5"):
        PlantSettings(uncertainty=-0.5)


def test_disturbance_shape_is_checked():
    """A disturbance whose rows do not match its joints is refused."""
    with pytest.raises(ConfigError, match="one row per joint"):
        Disturbance(amplitudes=((1.0, 0.0, 0.0, 0.0),), position_gains=(1.0, 1.0))
