"""Inverse kinematics: the task's path mapped to joint references q_des, v_des, a_des.

Position IK is Newton's method on the end-effector origin (a damped least-squares step), warm-started
along the path from the previous solution, so it stays on one continuous branch (elbow-up for the
default arm, from its seed). For three joints v_des = J^+ x_dot and a_des = J^+ (x_ddot - dJ/dt v_des).

A redundant arm (more than three joints) has a family of solutions for each point: the reference
keeps the null-space coordinates of its posture fixed (an extended Jacobian: the n - 3 directions
that do not move the end effector at the posture are held), so q(t) is smooth and v, a are exact.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .errors import ConfigError, ModelError, TaskUnreachable
from .model import RobotModel
from .reference import Reference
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


def solve_position_ik(
    model: RobotModel,
    target: np.ndarray,
    q0: np.ndarray,
    *,
    tol: float = 1e-12,
    max_iterations: int = 100,
    damping: float = 1e-9,
) -> IkResult:
    """Find q with ee_position(q) = target [m], starting from q0 [rad]; never raises.

    Damped least-squares Newton steps dq = J^T (J J^T + damping I)^-1 e, halved while they make the
    error grow, so that a far start does not overshoot.
    """
    q = np.array(q0, dtype=float)
    target = np.asarray(target, dtype=float)
    p, J = model.ee_kinematics(q)
    err = target - p
    norm = math.sqrt(err @ err)
    for it in range(1, max_iterations + 1):
        if norm < tol:
            return IkResult(q, True, norm, it - 1)
        dq = J.T @ np.linalg.solve(J @ J.T + damping * _EYE3, err)
        for _ in range(30):
            p_new, J_new = model.ee_kinematics(q + dq)
            err_new = target - p_new
            norm_new = math.sqrt(err_new @ err_new)
            if norm_new < norm or norm_new < tol:
                break
            dq *= 0.5
        q, J, err, norm = q + dq, J_new, err_new, norm_new
    return IkResult(q, norm < tol, norm, max_iterations)


def _redundant_reference(
    model: RobotModel, task: CartesianTask, t: np.ndarray, posture: np.ndarray, tol: float
) -> Reference:
    """Extended-Jacobian IK: the position task plus C (q - posture) = 0, with C spanning the null space
    of J at the posture. The system is square, so q(t) is a smooth (and, on a closed path, cyclic)
    function of the path, and v, a solve [J; C] v = [x_dot; 0], [J; C] a = [x_ddot - dJ/dt v; 0] exactly.
    """
    n = model.n
    _, _, Vt = np.linalg.svd(model.ee_jacobian(posture))
    C = Vt[3:]  # (n - 3, n): directions that do not move the end effector at the posture
    P, Pd, Pdd = task.position(t), task.velocity(t), task.acceleration(t)
    N = len(t)
    Q = np.empty((N, n))
    Jac = np.empty((N, n, n))
    guess = posture.copy()
    zeros = np.zeros(n - 3)
    for i in range(N):
        if i >= 3:
            guess = 3.0 * (Q[i - 1] - Q[i - 2]) + Q[i - 3]
        elif i:
            guess = Q[i - 1]
        q = guess
        for _ in range(50):
            p, J = model.ee_kinematics(q)
            r = np.concatenate([P[i] - p, C @ (posture - q)])
            if math.sqrt(r @ r) < tol:
                break
            A = np.vstack([J, C])
            step = np.linalg.solve(A, r)
            q = q + min(1.0, 0.5 / max(1e-12, float(np.abs(step).max()))) * step
        else:
            raise _unreachable(
                t[i],
                P[i],
                f"is out of reach with the arm near its posture (IK residual {math.sqrt(r @ r):.3g})",
            )
        Q[i] = q
        Jac[i] = np.vstack([J, C])
    sigma_min = np.linalg.svd(Jac, compute_uv=False)[:, -1]
    bad = np.flatnonzero(sigma_min < 1e-6)
    if bad.size:
        i = int(bad[0])
        raise _unreachable(t[i], P[i], f"is at a singularity (smallest singular value {sigma_min[i]:.2e})")
    V = np.linalg.solve(Jac, np.concatenate([Pd, np.tile(zeros, (N, 1))], axis=1)[..., None])[..., 0]
    drift = np.empty((N, 3))
    for i in range(N):
        drift[i] = model.ee_jdot_v(Q[i], V[i])
    A = np.linalg.solve(Jac, np.concatenate([Pdd - drift, np.tile(zeros, (N, 1))], axis=1)[..., None])[..., 0]
    return Reference(t, Q, V, A)


COARSE_STEP = 0.01
"""Spacing of the sequential continuation along the path [s]; finer samples are solved in batches."""


def _unreachable(t: float, p: np.ndarray, why: str) -> TaskUnreachable:
    shown = [round(float(x), 4) for x in p]  # (Python's round: numpy's overflows on 1e308)
    return TaskUnreachable(
        f"task point {shown} m at t = {t:.3f} s {why}",
        t=float(t),
        point=(float(p[0]), float(p[1]), float(p[2])),
    )


def reach(model: RobotModel) -> float:
    """An upper bound of the end effector's distance from the world origin, at any q [m]: the
    lengths of every joint's placement and of the end effector's offset, plus each prismatic
    joint's travel (rotations keep lengths). inf for an arm whose joints are not all revolute or
    prismatic."""
    try:
        ints, floats, ee = model.fk_tables()
    except ModelError:
        return math.inf
    total = float(np.linalg.norm(floats[:, 9:12], axis=1).sum() + np.linalg.norm(ee[1:]))
    lower, upper = model.model.lowerPositionLimit, model.model.upperPositionLimit
    for _, kind, iq in ints:
        if kind == 1:  # (prismatic)
            total += max(abs(float(lower[iq])), abs(float(upper[iq])))
    return total


def _check_path(model: RobotModel, t: np.ndarray, P: np.ndarray, Pd: np.ndarray, Pdd: np.ndarray) -> None:
    """TaskUnreachable for the first sample whose point, speed or acceleration is not finite, or
    whose point lies beyond the arm's `reach`, before any IK: Newton's steps on such a point only
    overflow (numpy's warnings, then a NaN distance)."""
    finite = np.isfinite(P).all(axis=1) & np.isfinite(Pd).all(axis=1) & np.isfinite(Pdd).all(axis=1)
    if not finite.all():
        i = int(np.flatnonzero(~finite)[0])
        why = "is out of reach: its position, speed or acceleration is beyond any number (too large a task)"
        raise _unreachable(t[i], P[i], why)
    limit = reach(model)
    with np.errstate(over="ignore"):  # (a norm over 1e154 m is inf: beyond the reach all the same)
        far = np.linalg.norm(P, axis=1) > limit
    if far.any():
        i = int(np.flatnonzero(far)[0])
        why = f"is out of reach (the arm reaches at most {limit:.3g} m from the world origin)"
        raise _unreachable(t[i], P[i], why)


def _kinematics(model: RobotModel, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    P = np.empty((len(Q), 3))
    J = np.empty((len(Q), 3, model.n))
    for i, q in enumerate(Q):
        P[i], J[i] = model.ee_kinematics(q)
    return P, J


def joint_reference(
    model: RobotModel,
    task: CartesianTask,
    t: np.ndarray,
    q_seed: np.ndarray | tuple[float, ...] = DEFAULT_SEED,
    *,
    tol: float = 1e-12,
) -> Reference:
    """Joint references for the task at the increasing times t [s]; raises TaskUnreachable.

    1. Continuation: Newton from sample to sample along a coarse subset of t (COARSE_STEP apart),
       each warm-started from the previous solution moved by its velocity; this fixes the branch.
    2. Every sample: a cubic Hermite interpolation of the coarse solutions, then Newton steps for
       all samples at once until each is within tol [m].
    3. v_des = J^+ x_dot and a_des = J^+ (x_ddot - dJ/dt v_des), for all samples at once.
    """
    t = np.asarray(t, dtype=float)
    N = len(t)
    n = model.n
    with np.errstate(over="ignore", invalid="ignore"):  # (a path too large: _check_path says so)
        P_des, Pd, Pdd = task.position(t), task.velocity(t), task.acceleration(t)
    guess = np.array(q_seed, dtype=float)
    if guess.shape != (n,):
        raise _unreachable(
            t[0], P_des[0], f"cannot be solved from an IK seed of {guess.size} joints (the arm has {n})"
        )
    if n < 3:
        raise ConfigError(
            f"the Cartesian task moves the end effector in 3-D: it needs at least 3 joints, the arm has "
            f"{n} (use the joint task: --task joint)"
        )
    _check_path(model, t, P_des, Pd, Pdd)
    if n > 3:
        return _redundant_reference(model, task, t, guess, tol)

    # 1. Continuation on the coarse samples.
    spacing = float(np.median(np.diff(t))) if N > 1 else COARSE_STEP
    stride = max(1, round(COARSE_STEP / spacing))
    coarse = np.arange(0, N, stride)
    if coarse[-1] != N - 1:
        coarse = np.append(coarse, N - 1)
    Qc = np.empty((len(coarse), n))
    Vc = np.empty((len(coarse), n))
    for j, i in enumerate(coarse):
        if j:
            guess = Qc[j - 1] + (t[i] - t[coarse[j - 1]]) * Vc[j - 1]
        res = solve_position_ik(model, P_des[i], guess, tol=tol)
        if not res.converged:
            raise _unreachable(t[i], P_des[i], f"is out of reach (IK stopped {res.error:.3g} m away)")
        Qc[j] = res.q
        Vc[j] = np.linalg.solve(model.ee_jacobian(res.q), Pd[i])  # square: the arm has 3 joints

    # 2. Hermite guesses between the coarse solutions, then batched Newton.
    Q = np.empty((N, n))
    Q[coarse] = Qc
    seg = np.searchsorted(coarse, np.arange(N), side="right") - 1
    seg = np.clip(seg, 0, len(coarse) - 2) if len(coarse) > 1 else np.zeros(N, dtype=int)
    if len(coarse) > 1:
        i0, i1 = coarse[seg], coarse[seg + 1]
        h = (t[i1] - t[i0])[:, None]
        s = ((t - t[i0])[:, None]) / h
        h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
        Q = h00 * Qc[seg] + h10 * h * Vc[seg] + h01 * Qc[seg + 1] + h11 * h * Vc[seg + 1]
    else:
        Q[:] = Qc[0]
    for _ in range(20):
        P, J = _kinematics(model, Q)
        E = P_des - P
        err = np.linalg.norm(E, axis=1)
        todo = err >= tol
        if not todo.any():
            break
        Jt = J[todo]
        JJt = Jt @ Jt.transpose(0, 2, 1) + 1e-9 * np.eye(3)
        Q[todo] += np.einsum("nji,nj->ni", Jt, np.linalg.solve(JJt, E[todo][..., None])[..., 0])
    else:
        far = int(np.flatnonzero(todo)[0])
        raise _unreachable(t[far], P_des[far], f"is out of reach (IK stopped {err[far]:.3g} m away)")

    # 3. Velocities and accelerations.
    sigma_min = np.linalg.svd(J, compute_uv=False)[:, -1]
    bad = np.flatnonzero(sigma_min < 1e-6)
    if bad.size:
        row = int(bad[0])
        raise _unreachable(
            t[row],
            P_des[row],
            f"is at a singularity (smallest singular value of J {sigma_min[row]:.2e} m/rad)",
        )
    V = np.linalg.solve(J, Pd[..., None])[..., 0]  # J is square (3 joints) and regular here
    drift = np.empty((N, 3))
    for row in range(N):
        drift[row] = model.ee_jdot_v(Q[row], V[row])
    A = np.linalg.solve(J, (Pdd - drift)[..., None])[..., 0]
    return Reference(t, Q, V, A)
