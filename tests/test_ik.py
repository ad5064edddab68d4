"""Inverse kinematics and the joint reference of the letter's task."""

from __future__ import annotations

import numpy as np
import pytest

from smc_core import CartesianTask, SimConfig, TaskUnreachable, joint_reference, solve_position_ik


def test_fk_of_the_reference_reproduces_the_path(model, default_reference):
    """FK(q_des(t)) equals the letter's Cartesian path to better than 1e-9 m over the 20 s."""
    ref = default_reference
    path = SimConfig().task.position(ref.t)
    assert np.abs(model.ee_positions(ref.q) - path).max() < 1e-9


def test_reference_derivatives_match_central_differences(default_reference):
    """v_des and a_des are the time derivatives of q_des (central differences at dt = 1 ms)."""
    ref = default_reference
    dt = ref.t[1] - ref.t[0]
    v_fd = (ref.q[2:] - ref.q[:-2]) / (2 * dt)
    a_fd = (ref.q[2:] - 2 * ref.q[1:-1] + ref.q[:-2]) / dt**2
    assert np.abs(v_fd - ref.v[1:-1]).max() < 1e-6
    assert np.abs(a_fd - ref.a[1:-1]).max() < 1e-4


def test_reference_stays_elbow_up_and_continuous(model, default_reference):
    """The elbow (joint 3 origin) stays above the shoulder-to-wrist line, and q_des never jumps."""
    ref = default_reference
    for q in ref.q[::500]:
        placements = model.joint_placements(q)
        shoulder, elbow = placements[1][:3, 3], placements[2][:3, 3]
        tip = model.ee_position(q)
        line = tip - shoulder
        # Height of the elbow above the line, in the arm's vertical plane.
        s = np.dot(elbow - shoulder, line) / np.dot(line, line)
        assert (elbow - (shoulder + s * line))[2] > 0.05
    assert np.abs(np.diff(ref.q, axis=0)).max() < 1e-3


def test_ik_reports_non_convergence_instead_of_raising(model):
    """solve_position_ik on a point 3 m away returns converged=False with the remaining error."""
    res = solve_position_ik(model, np.array([3.0, 0.0, 0.7]), np.array([0.0, 0.7, -0.3]))
    assert not res.converged
    assert res.error > 1.0


def test_unreachable_task_is_refused_with_time_and_point(model):
    """A path that leaves the workspace raises TaskUnreachable at the first point out of reach."""
    task = CartesianTask(center=(1.0, 0.2, 0.7), drift=0.05)  # drifts out past the 1.10 m reach
    t = np.arange(0.0, 10.0, 0.01)
    with pytest.raises(TaskUnreachable, match=r"at t = \d+\.\d+ s is out of reach") as info:
        joint_reference(model, task, t)
    assert 0.0 < info.value.t < 10.0
    assert len(info.value.point) == 3
