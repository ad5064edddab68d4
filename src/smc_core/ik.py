"""Inverse kinematics: the task's path mapped to joint references q_des, v_des, a_des.

Position IK is Newton's method on the end-effector origin (a damped least-squares step), warm-started
along the path from the previous solution, so it stays on one continuous branch (elbow-up for the
default arm, from its seed). Then v_des = J^+ x_dot and a_des = J^+ (x_ddot - dJ/dt v_des).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .errors import TaskUnreachable
from .model import RobotModel
from .trajectory import CartesianTask

_EYE3 = np.eye(3)

DEFAULT_SEED = (0.2, 0.7, -0.3)
"""An elbow-up configuration near the start of the letter's path, for the default arm [rad]."""


class IkResult(NamedTuple):
    """Outcome of one position-IK solve."""

    q: np.ndarray
    """Joint configuration reached [rad]."""
    converged: bool
    """Whether the position error fell below the tolerance."""
    error: float
    """Remaining position error |p(q) - p_target| [m]."""
    iterations: int
    """Newton iterations used."""


class Reference(NamedTuple):
    """Joint references sampled on a time grid; arrays of shape (N, n) (t: (N,))."""

    t: np.ndarray
    """Sample times [s]."""
    q: np.ndarray
    """Desired joint positions [rad]."""
    v: np.ndarray
    """Desired joint velocities [rad/s]."""
    a: np.ndarray
    """Desired joint accelerations [rad/s^2]."""


def solve_position_ik(
    model: RobotModel,
    target: np.ndarray,
    q0: np.ndarray,
    *,
    tol: float = 1e-12,
    max_iterations: int = 100,
    damping: float = 1e-9,
) -> IkResult:
    """Find q with ee_position(q) = target [m], starting from q0 [rad]; never raises."""
    q = np.array(q0, dtype=float)
    target = np.asarray(target, dtype=float)
    err = target - model.ee_position(q)
    norm = math.sqrt(err @ err)
    for it in range(1, max_iterations + 1):
        if norm < tol:
            return IkResult(q, True, norm, it - 1)
        J = model.ee_jacobian(q)
        dq = J.T @ np.linalg.solve(J @ J.T + damping * _EYE3, err)
        # Halve the step while it makes things worse, so that far starts do not overshoot wildly.
        for _ in range(20):
            q_new = q + dq
            err_new = target - model.ee_position(q_new)
            norm_new = math.sqrt(err_new @ err_new)
            if norm_new < norm or norm_new < tol:
                break
            dq *= 0.5
        q, err, norm = q_new, err_new, norm_new
    return IkResult(q, norm < tol, norm, max_iterations)


def joint_reference(
    model: RobotModel,
    task: CartesianTask,
    t: np.ndarray,
    q_seed: np.ndarray | tuple[float, ...] = DEFAULT_SEED,
    *,
    tol: float = 1e-12,
) -> Reference:
    """Joint references for the task at the increasing times t [s]; raises TaskUnreachable.

    Positions come from Newton, warm-started by quadratic extrapolation of the previous three
    solutions (one Newton step per sample at a fine grid); velocities and accelerations are then
    solved for all samples at once.
    """
    t = np.asarray(t, dtype=float)
    p, pd, pdd = task.position(t), task.velocity(t), task.acceleration(t)
    n = model.n
    N = len(t)
    guess = np.array(q_seed, dtype=float)
    if guess.shape != (n,):
        raise TaskUnreachable(
            f"IK seed has {guess.size} joints, the arm has {n}", t=float(t[0]), point=tuple(p[0])
        )
    Q = np.empty((N, n))
    Jac = np.empty((N, 3, n))
    for i in range(N):
        if i >= 3:
            guess = 3.0 * (Q[i - 1] - Q[i - 2]) + Q[i - 3]
        elif i >= 1:
            guess = Q[i - 1]
        res = solve_position_ik(model, p[i], guess, tol=tol)
        if not res.converged:
            raise TaskUnreachable(
                f"task point {np.round(p[i], 4).tolist()} m at t = {t[i]:.3f} s is out of reach "
                f"(IK stopped {res.error:.3g} m away)",
                t=float(t[i]),
                point=tuple(float(x) for x in p[i]),
            )
        Q[i] = res.q
        Jac[i] = model.ee_jacobian(res.q)
    sigma_min = np.linalg.svd(Jac, compute_uv=False)[:, -1]
    bad = np.flatnonzero(sigma_min < 1e-6)
    if bad.size:
        i = int(bad[0])
        raise TaskUnreachable(
            f"task point {np.round(p[i], 4).tolist()} m at t = {t[i]:.3f} s is at a singularity "
            f"(smallest singular value of the Jacobian {sigma_min[i]:.2e} m/rad)",
            t=float(t[i]),
            point=tuple(float(x) for x in p[i]),
        )
    J_pinv = np.linalg.pinv(Jac)
    V = np.einsum("nij,nj->ni", J_pinv, pd)
    drift = np.array([model.ee_jdot_v(Q[i], V[i]) for i in range(N)])
    A = np.einsum("nij,nj->ni", J_pinv, pdd - drift)
    return Reference(t, Q, V, A)
