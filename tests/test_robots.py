"""Other arms: each named robot loads, its task is reachable, and the letter's comparison holds on it."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from docs_match import assert_matches, beyond_labels
from script_module import load

from smc_core import ModelError, RobotModel, SimConfig, make_reference, run_controllers
from smc_core.robots import ROBOTS, custom, get, load_model, robot_config
from smc_core.trajectory import JointTask

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module", params=list(ROBOTS))
def arm(request):
    """(spec, model, config, reference) of one named arm, 10 s at dt = 1 ms."""
    spec = get(request.param)
    model = load_model(spec)
    config = dataclasses.replace(robot_config(spec, model), duration=10.0)
    return spec, model, config, make_reference(model, config)


def test_model_loads_with_grippers_locked(arm):
    """The arm loads from example-robot-data with its gripper and finger joints locked away."""
    spec, model, config, _ = arm
    assert model.n == len(spec.posture) == len(config.initial_offset)
    assert not any(word in j.lower() for j in model.joint_names for word in ("finger",))
    assert config.plant.disturbance.n == model.n


def test_fk_of_the_reference_reproduces_the_task(arm):
    """FK(q_des(t)) equals the task's path to 1e-9 m over 10 s, and q_des moves smoothly."""
    _, model, config, ref = arm
    assert np.abs(model.ee_positions(ref.q) - config.task.position(ref.t)).max() < 1e-9
    assert np.abs(np.diff(ref.q, axis=0)).max() < 2e-3


def test_reference_velocity_is_the_derivative_of_the_positions(arm):
    """v_des integrates to q_des (trapezoid over 10 s) to 1e-6 rad: the derivatives belong to the path."""
    _, _, _, ref = arm
    dt = ref.t[1] - ref.t[0]
    integrated = ref.q[0] + np.concatenate(
        [[0 * ref.v[0]], np.cumsum((ref.v[1:] + ref.v[:-1]) * dt / 2, axis=0)]
    )
    assert np.abs(integrated - ref.q).max() < 1e-6


@pytest.mark.docs_numbers
def test_observer_smc_beats_smc_on_error_and_chattering_as_the_docs_table_says(arm):
    """Both run 10 s without diverging; USOSMO-SMC's RMS error and torque variation are 10x lower;
    and the arm's row of the docs' table (docs/figures/arms.md) is what these runs measure."""
    spec, model, config, _ = arm
    runs = {r.name: r for r in run_controllers(config, model=model)}
    smc, usosmo = runs["smc"].metrics, runs["usosmo"].metrics
    assert max(usosmo["rms_error_joint"]) * 10 <= max(smc["rms_error_joint"])
    assert max(usosmo["torque_tv_per_s"]) * 10 <= max(smc["torque_tv_per_s"])
    table = load("robots_table")
    assert config.duration == table.DURATION
    row = table.row(spec, model.n, {name: r.metrics for name, r in runs.items()})
    committed = [
        line
        for line in (ROOT / "docs" / "figures" / "arms.md").read_text().splitlines()
        if line.startswith(f"| {spec.name}: ")
    ]
    assert len(committed) == 1, (
        f"docs/figures/arms.md has no row for {spec.name}: run scripts/robots_table.py"
    )
    tolerance = beyond_labels(table.TOLERANCE, table.WIDER.get(spec.name))
    assert_matches(committed[0], row.rstrip("\n"), tolerance, "run scripts/robots_table.py")


def test_a_ur5_locked_to_three_joints_is_the_letters_topology():
    """Locking the UR5's wrist leaves yaw-pitch-pitch: three joints, the task still solved exactly."""
    spec = dataclasses.replace(
        get("ur5"),
        lock=(("wrist_1_joint", -1.57), ("wrist_2_joint", -1.57), ("wrist_3_joint", 0.0)),
        posture=(0.0, -1.0, 1.6),
    )
    model = load_model(spec)
    assert model.joint_names == ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint")
    config = dataclasses.replace(robot_config(spec, model), duration=3.0)
    ref = make_reference(model, config)
    assert np.abs(model.ee_positions(ref.q) - config.task.position(ref.t)).max() < 1e-9


def test_joint_task_needs_no_ik_and_has_exact_derivatives(model):
    """A JointTask starts at its centre and its v, a are the exact derivatives of q."""
    task = JointTask(center=(0.2, 0.7, -0.3), amplitude=0.2, omega=1.0)
    ref = make_reference(model, SimConfig(task=task, duration=2.0))
    assert ref.q[0] == pytest.approx([0.2, 0.7, -0.3])
    dt = ref.t[1] - ref.t[0]
    assert np.abs((ref.q[2:] - ref.q[:-2]) / (2 * dt) - ref.v[1:-1]).max() < 1e-6
    assert np.abs((ref.v[2:] - ref.v[:-2]) / (2 * dt) - ref.a[1:-1]).max() < 1e-6


def test_any_urdf_gets_a_task_that_starts_where_its_end_effector_is(model):
    """custom() places the letter's circle so that q_des(0) is the all-zero posture."""
    spec, m = custom(model.path, "ee")
    config = dataclasses.replace(robot_config(spec, m), duration=1.0)
    ref = make_reference(m, config)
    assert np.abs(ref.q[0]).max() < 1e-6


def test_unknown_robot_and_bad_lock_are_refused(model):
    """An unknown name lists the choices; locking a joint the URDF lacks says so."""
    with pytest.raises(ModelError, match="unknown robot 'pr2'; choose from arm3, ur5"):
        get("pr2")
    with pytest.raises(ModelError, match=r"cannot lock \['elbow'\]: no such joint"):
        RobotModel(model.path, lock={"elbow": 0.0})


def test_one_function_resolves_an_arm_for_the_cli_and_the_dashboard(tmp_path):
    """robots.resolve names a built-in arm, a URDF (which wins), another end-effector frame, and
    extra locks (the posture keeps the remaining joints' entries); an unknown name is a ModelError."""
    from smc_core import DEFAULT_URDF, ModelError
    from smc_core.robots import resolve

    spec, model = resolve("arm3")
    assert spec.name == "arm3" and model.n == 3
    spec, model = resolve("arm3", urdf=DEFAULT_URDF)
    assert spec.name == "custom" and model.n == 3
    spec, model = resolve("arm3", lock={"joint3": 0.2})
    assert model.joint_names == ("joint1", "joint2") and len(spec.posture) == 2
    with pytest.raises(ModelError, match="arm3"):
        resolve("no-such-arm")
