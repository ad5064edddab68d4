"""USOSMO (letter eq. 4-5, sign fixed per docs/letter.md §2) on a plant whose uncertainty is known."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from smc_core import ConfigError, ObserverGains, observer_step, psi1, psi2

GAINS = ObserverGains()


@given(eps=st.floats(-50.0, 50.0).filter(lambda x: abs(x) > 1e-6), alpha=st.floats(0.0, 20.0))
def test_psi2_is_psi1_derivative_times_psi1(eps, alpha):
    """Psi2 = Psi1' Psi1, the uniform robust exact differentiator's pair (Cruz-Zavala et al.)."""
    h = 1e-5 * abs(eps)  # relative step: sqrt(|eps|) bends sharply near 0
    d_psi1 = (psi1(eps + h, alpha) - psi1(eps - h, alpha)) / (2 * h)
    assert psi2(eps, alpha) == pytest.approx(d_psi1 * psi1(eps, alpha), rel=1e-4)


def test_psi_functions_are_odd_and_zero_at_zero():
    """Psi1 and Psi2 are odd and vanish at 0 (sign(0) = 0)."""
    e = np.array([-2.0, -0.3, 0.0, 0.3, 2.0])
    assert np.allclose(psi1(e, 3.0), -psi1(-e, 3.0))
    assert np.allclose(psi2(e, 3.0), -psi2(-e, 3.0))
    assert psi1(0.0, 3.0) == 0.0 and psi2(0.0, 3.0) == 0.0


def _observe(delta_of_t, *, sign: float = 1.0, duration: float = 4.0, dt: float = 1e-4):
    """Run the observer on v' = a_nom + delta(t) for one joint; return t, delta, delta_hat."""
    n = int(duration / dt)
    v, x2, dh = 0.0, np.zeros(1), np.zeros(1)
    ts, ds, dhs = [], [], []
    for k in range(n):
        t = k * dt
        a_nom = math.sin(3 * t)  # some known nominal acceleration
        d = delta_of_t(t)
        x2_new, dh_new = observer_step(x2, dh, np.array([v]), np.array([a_nom]), GAINS, dt)
        if sign < 0:  # the letter's printed sign: delta_hat' = -pi2 Psi2(eps)
            dh_new = dh - (dh_new - dh)
        ts.append(t)
        ds.append(d)
        dhs.append(dh[0])
        x2, dh = x2_new, dh_new
        v += dt * (a_nom + d)
        if not abs(dh[0]) < 1e6:
            break
    return np.array(ts), np.array(ds), np.array(dhs)


def test_observer_converges_to_a_constant_uncertainty():
    """Under a constant delta = 5 rad/s^2, delta_hat reaches it within 2 s and then only chatters.

    The discrete sign term makes delta_hat step by dt pi2 / 2 = 3e-3 rad/s^2 about the truth.
    """
    t, d, dh = _observe(lambda t: 5.0)
    late = t >= 2.0
    assert np.abs(dh[late] - d[late]).max() < 2 * 1e-4 * GAINS.pi2 / 2


def test_observer_tracks_a_sinusoidal_uncertainty():
    """Under delta = 4 sin(2t), the estimation error after 2 s is below 2 % of the amplitude."""
    t, d, dh = _observe(lambda t: 4.0 * math.sin(2.0 * t))
    late = t >= 2.0
    assert np.abs(dh[late] - d[late]).max() < 0.08


def test_the_letters_printed_sign_makes_the_observer_diverge():
    """With the letter's delta_hat' = -pi2 Psi2(eps) the estimate runs away (docs/letter.md §2 fixes it)."""
    _, d, dh = _observe(lambda t: 5.0, sign=-1.0)
    assert np.abs(dh - d).max() > 100.0


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("pi1", -1.0, r"ObserverGains.pi1 must be > 0, got -1.0"),
        ("pi2", 0.0, r"ObserverGains.pi2 must be > 0, got 0.0"),
        ("alpha", float("nan"), r"ObserverGains.alpha must be finite, got nan"),
    ],
)
def test_bad_gains_are_refused(field, value, message):
    """A non-positive or non-finite observer gain raises ConfigError naming it."""
    with pytest.raises(ConfigError, match=message):
        ObserverGains(**{field: value})
