"""The public settings raise SmcError (ConfigError) for any bad value, never a bare Python error."""

from __future__ import annotations

import dataclasses
import math
import pickle

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smc_core import (
    ConfigError,
    ModelError,
    ObserverGains,
    PlantSettings,
    SimConfig,
    Simulation,
    SimulationDiverged,
    SmcError,
    SmcGains,
    TaskUnreachable,
    WorkersLost,
)
from smc_core.plant import Disturbance
from smc_core.trajectory import CartesianTask, JointTask

# Anything a caller might pass for a number: huge ints, nan, inf, negatives, strings, None, tuples.
weird = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**400), max_value=10**400),
    st.sampled_from([None, "1", True, (), (1.0,), (1.0, 2.0, 3.0), (math.nan,), [1.0], -1e300]),
)

FIELDS = {
    SmcGains: ("beta", "gamma", "rho", "delta_bound", "boundary_layer"),
    ObserverGains: ("pi1", "pi2", "alpha"),
    PlantSettings: ("uncertainty", "disturbance_scale", "coulomb", "viscous", "friction", "joint_scale"),
    Disturbance: ("exponent", "position_gains", "frequencies", "amplitudes"),
    CartesianTask: ("center", "radius", "omega", "drift"),
    SimConfig: ("dt", "duration", "substeps", "initial_offset", "max_speed", "posture", "task", "controller"),
}


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(kind=st.sampled_from(sorted(FIELDS, key=lambda k: k.__name__)), data=st.data())
def test_any_bad_field_raises_smc_error_only(kind, data):
    """Setting any field of any settings class to any value either works or raises an SmcError."""
    field = data.draw(st.sampled_from(FIELDS[kind]))
    value = data.draw(weird)
    try:
        obj = kind(**{field: value})
    except SmcError:
        return
    assert isinstance(obj, kind)


@pytest.mark.parametrize(
    "make",
    [
        lambda: SmcGains(beta=10**400),
        lambda: Disturbance(exponent=-1),
        lambda: Disturbance(exponent=math.nan),
        lambda: CartesianTask(center=(1, 2)),
        lambda: SimConfig(task="circle"),
        lambda: JointTask(center=None),
        lambda: PlantSettings(friction="no"),
    ],
)
def test_the_values_a_tester_found_are_refused_in_words(make):
    """Each case a fuzz run found raising OverflowError, ZeroDivisionError, TypeError... is a ConfigError."""
    with pytest.raises(SmcError):
        make()


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    pi=st.floats(min_value=1e-3, max_value=1e300),
    k=st.floats(min_value=0.0, max_value=1e300),
    controller=st.sampled_from(["smc", "usosmo"]),
)
def test_a_short_run_with_extreme_gains_ends_or_diverges_and_logs_only_finite_numbers(
    model, pi, k, controller
):
    """Whatever the gains, a run either finishes or raises SimulationDiverged, and its log is finite."""
    config = SimConfig(
        controller=controller,
        duration=0.05,
        task=JointTask(center=(0.0, 0.5, -0.5)),
        smc=SmcGains(gamma=k, rho=k),
        observer=ObserverGains(pi1=pi, pi2=pi),
    )
    sim = Simulation(dataclasses.replace(config), model)
    try:
        sim.run()
    except SmcError:
        assert sim.diverged is not None
    assert all(math.isfinite(x) for x in sim.log.matrix().ravel()) if len(sim.log) else True


ERRORS = [
    SmcError("a"),
    ConfigError("b"),
    ModelError("c"),
    TaskUnreachable("d", t=21.5, point=(1.0, 0.2, 0.3)),
    SimulationDiverged("e", t=3.0, joint=2, value=math.inf),
    WorkersLost("f"),
]


def _subclasses(cls: type) -> set[type]:
    return {cls}.union(*(_subclasses(sub) for sub in cls.__subclasses__()))


def test_every_error_crosses_a_process_boundary_whole():
    """Workers (the reference's, a controller's, a sweep's) send errors back pickled."""
    assert {type(e) for e in ERRORS} == _subclasses(SmcError)
    for error in ERRORS:
        back = pickle.loads(pickle.dumps(error))
        assert type(back) is type(error) and str(back) == str(error) and vars(back) == vars(error)
