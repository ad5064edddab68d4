"""RobotModel: the nominal dynamics and kinematics of the URDF, and its refusal of unusable files."""

from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from smc_core import ModelError, RobotModel

angles = st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3).map(np.array)
rates = st.lists(st.floats(-5.0, 5.0), min_size=3, max_size=3).map(np.array)


@settings(max_examples=60, deadline=None)
@given(q=angles)
def test_inertia_is_symmetric_positive_definite(model, q):
    """H0(q) is symmetric positive definite everywhere."""
    H = model.inertia(q)
    assert np.allclose(H, H.T)
    assert np.linalg.eigvalsh(H).min() > 1e-4


@settings(max_examples=60, deadline=None)
@given(q=angles, v=rates, a=rates)
def test_forward_dynamics_inverts_inverse_dynamics(model, q, v, a):
    """aba(q, v, rnea(q, v, a)) == a."""
    assert np.allclose(model.aba(q, v, model.rnea(q, v, a)), a, atol=1e-9)


@settings(max_examples=30, deadline=None)
@given(q=angles, v=rates, a=rates)
def test_rnea_is_inertia_times_acceleration_plus_nonlinear_effects(model, q, v, a):
    """rnea(q, v, a) = H0(q) a + V0(q, v) v + G0(q), the letter's eq. (1) without friction."""
    assert np.allclose(model.rnea(q, v, a), model.inertia(q) @ a + model.nonlinear_effects(q, v), atol=1e-9)


def test_default_arm_matches_docs_letter(model):
    """At q = 0 the upper arm points up and the forearm forward: ee at (0.55, 0, 1.25) m; 26 kg moved."""
    assert model.n == 3
    assert model.joint_names == ("joint1", "joint2", "joint3")
    assert np.allclose(model.ee_position(np.zeros(3)), [0.55, 0.0, 1.25])
    assert np.allclose(model.gravity, [0, 0, -9.81])
    masses = [inertia.mass for inertia in model.model.inertias[1:]]
    assert masses == pytest.approx([10.0, 8.0, 8.0])


@settings(max_examples=30, deadline=None)
@given(q=angles, v=rates)
def test_jacobian_and_drift_match_finite_differences(model, q, v):
    """J(q) v and dJ/dt v equal central differences of the end-effector position along q + t v."""
    h = 1e-5
    p = lambda s: model.ee_position(q + s * v)  # noqa: E731
    velocity = (p(h) - p(-h)) / (2 * h)
    acceleration = (p(h) - 2 * p(0.0) + p(-h)) / (h * h)
    assert np.allclose(model.ee_jacobian(q) @ v, velocity, atol=1e-6)
    assert np.allclose(model.ee_jdot_v(q, v), acceleration, atol=1e-3)


def test_missing_file_is_a_model_error(tmp_path):
    """A URDF path that does not exist raises ModelError naming it."""
    with pytest.raises(ModelError, match=r"URDF file not found: .*nope\.urdf"):
        RobotModel(tmp_path / "nope.urdf")


def test_malformed_urdf_is_a_model_error(tmp_path):
    """A file that is not a URDF raises ModelError, not pinocchio's exception."""
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot")
    with pytest.raises(ModelError, match="cannot parse URDF"):
        RobotModel(bad)


def test_missing_end_effector_frame_lists_the_frames(model):
    """Asking for a frame the URDF lacks raises ModelError listing the frames it has."""
    with pytest.raises(ModelError, match=r"no frame named 'tool0'; its frames are: .*forearm.*ee"):
        RobotModel(model.path, ee_frame="tool0")


def test_urdf_without_joints_is_refused(tmp_path):
    """A URDF with nothing to move raises ModelError."""
    f = tmp_path / "rigid.urdf"
    f.write_text("<robot name='r'><link name='base'/></robot>")
    with pytest.raises(ModelError, match="has no movable joint"):
        RobotModel(f, ee_frame="base")


ONE_JOINT = """<robot name="one">
  <link name="base"/>
  <link name="l1"><inertial><mass value="{mass}"/><origin xyz="0.25 0 0"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l2"><inertial><mass value="1"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="ee"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>{limit}</joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="100" velocity="10"/>{mimic}</joint>
  <joint name="jee" type="fixed"><parent link="l2"/><child link="ee"/><origin xyz="{origin} 0 0"/></joint>
</robot>"""
LIMIT = '<limit lower="-3" upper="3" effort="100" velocity="10"/>'


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"mass": "ten"}, "link 'l1' has <mass value='ten'>, which is not a finite number"),
        ({"mass": "-1"}, "link 'l1' has a negative mass (-1)"),
        ({"origin": "nan"}, "joint 'jee' has <origin xyz='nan 0 0'>, which is not a finite number"),
        ({"limit": ""}, "revolute joint 'j1' has no <limit>"),
        ({"mimic": '<mimic joint="j1"/>'}, "joint 'j2' mimics 'j1'; mimic joints are not supported"),
    ],
)
def test_a_urdf_that_would_be_guessed_at_is_refused_with_its_cause(tmp_path, fields, message):
    """A massless link from <mass value="ten"/>, a mimic joint simulated as free, a NaN: refused, said."""
    values = {"mass": "1", "origin": "0.5", "limit": LIMIT, "mimic": "", **fields}
    path = tmp_path / "arm.urdf"
    path.write_text(ONE_JOINT.format(**values))
    with pytest.raises(ModelError, match=re.escape(message)):
        RobotModel(path)


def test_a_locked_mimic_joint_is_accepted(tmp_path):
    """Locking the mimicking joint leaves no joint that would be simulated wrongly."""
    path = tmp_path / "arm.urdf"
    path.write_text(ONE_JOINT.format(mass="1", origin="0.5", limit=LIMIT, mimic='<mimic joint="j1"/>'))
    assert RobotModel(path, lock={"j2": 0.0}).n == 1


def test_a_path_that_is_not_a_file_says_so():
    """/dev/null exists but is not a URDF file: said as such, not as 'not found'."""
    with pytest.raises(ModelError, match="is not a file"):
        RobotModel("/dev/null")


def test_a_cartesian_task_on_fewer_than_three_joints_says_why(tmp_path):
    """A 1-joint arm cannot follow a 3-D path: a ConfigError pointing to the joint task, no LinAlgError."""
    from smc_core import ConfigError, SimConfig, make_reference

    path = tmp_path / "arm.urdf"
    path.write_text(ONE_JOINT.format(mass="1", origin="0.5", limit=LIMIT, mimic=""))
    model = RobotModel(path, lock={"j2": 0.0})
    with pytest.raises(ConfigError, match="needs at least 3 joints"):
        make_reference(model, SimConfig(initial_offset=(0.1,), posture=(0.0,), duration=1.0))


def test_an_arm_without_mass_or_with_a_negative_inertia_is_refused(tmp_path):
    """Every mass zero, or an inertia with a negative eigenvalue (ixx = -5): refused, said (both ran
    without a word)."""
    path = tmp_path / "arm.urdf"
    massless = ONE_JOINT.format(mass="0", origin="0.5", limit=LIMIT, mimic="").replace(
        '<mass value="1"/>', '<mass value="0"/>'
    )
    path.write_text(massless)
    with pytest.raises(ModelError, match="every link's mass is zero"):
        RobotModel(path)
    path.write_text(
        ONE_JOINT.format(mass="1", origin="0.5", limit=LIMIT, mimic="").replace('ixx="0.01"', 'ixx="-5"', 1)
    )
    with pytest.raises(ModelError, match="link 'l1' has an inertia that is not positive semidefinite"):
        RobotModel(path)
