"""The batch's own compiled arithmetic: its online metrics and the end-effector positions they need.

`BatchSimulation` accumulates its steady-state metrics every step; in numpy that was most of a
run-step beside the dynamics (a forward kinematics of some 30 small array calls, then a dozen masked
sums). Here it is one call per step, compiled by numba as the laws are (`jit.law`: on first
lookup, cached on disk), over the (n, B) columns of the laws' arrays.

    acc    (5, n, B)  E2 (sum of e^2), EMAX (max |e|), TV (sum of |tau - tau_prev|), D2 (sum of
                      (delta - delta_hat)^2), TP (tau of the previous step)
    cart   (3, B)     sum of the squared Cartesian error, per axis

The definitions are `metrics.summarize`'s; `tests/test_batch.py` checks them against the single run.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from . import laws
from .jit import hide_laws, looked_up
from .jit import law as _law

E2, EMAX, TV, D2, TP = range(5)
ACC_ROWS = 5


@_law
def ee_positions(ints, floats, ee, Q, out) -> None:
    """End-effector origins of the columns of Q (n, B) into out (3, B) [m]: the forward kinematics of
    `RobotModel.fk_tables`, composed as pinocchio does (p_i = p_parent + R_parent p_l, R_i =
    R_parent R_l R_joint(q))."""
    J = ints.shape[0]
    R = np.empty((J + 1, 3, 3))
    p = np.empty((J + 1, 3))
    j_ee = int(ee[0])
    for b in range(Q.shape[1]):
        for r in range(3):
            p[0, r] = 0.0
            for c in range(3):
                R[0, r, c] = 1.0 if r == c else 0.0
        for i in range(1, J + 1):
            parent, kind, iq = ints[i - 1, 0], ints[i - 1, 1], ints[i - 1, 2]
            f = floats[i - 1]
            q = Q[iq, b]
            for r in range(3):
                p[i, r] = (
                    p[parent, r] + R[parent, r, 0] * f[9] + R[parent, r, 1] * f[10] + R[parent, r, 2] * f[11]
                )
                for c in range(3):
                    R[i, r, c] = (
                        R[parent, r, 0] * f[c] + R[parent, r, 1] * f[3 + c] + R[parent, r, 2] * f[6 + c]
                    )
            ax, ay, az = f[12], f[13], f[14]
            if kind == 0:  # R_i <- R_i (I + sin q K + (1 - cos q) K^2), K = [axis]x
                s, v = math.sin(q), 1.0 - math.cos(q)
                m00, m01, m02 = 1.0 - v * (ay * ay + az * az), -s * az + v * ax * ay, s * ay + v * ax * az
                m10, m11, m12 = s * az + v * ax * ay, 1.0 - v * (ax * ax + az * az), -s * ax + v * ay * az
                m20, m21, m22 = -s * ay + v * ax * az, s * ax + v * ay * az, 1.0 - v * (ax * ax + ay * ay)
                for r in range(3):
                    x, y, z = R[i, r, 0], R[i, r, 1], R[i, r, 2]
                    R[i, r, 0] = x * m00 + y * m10 + z * m20
                    R[i, r, 1] = x * m01 + y * m11 + z * m21
                    R[i, r, 2] = x * m02 + y * m12 + z * m22
            else:
                for r in range(3):
                    p[i, r] += (R[i, r, 0] * ax + R[i, r, 1] * ay + R[i, r, 2] * az) * q
        for r in range(3):
            out[r, b] = p[j_ee, r] + R[j_ee, r, 0] * ee[1] + R[j_ee, r, 1] * ee[2] + R[j_ee, r, 2] * ee[3]


@_law
def accumulate(first, fk, q, q_des, ee, ee_des, tau, delta, delta_hat, active, acc, cart) -> None:
    """Add one step to the online metrics of the active columns: q, tau, delta, delta_hat (n, B), the
    step's q_des (n,) and end-effector target ee_des (3,); ee (3, B) receives the end-effector
    positions (fk: `RobotModel.fk_tables`). `first`: the first step summed (no torque variation
    yet). tau is kept as the next step's previous."""
    n, B = q.shape
    ee_positions(fk[0], fk[1], fk[2], q, ee)
    for b in range(B):
        if not active[b]:
            continue
        for j in range(n):
            e = q[j, b] - q_des[j]
            acc[E2, j, b] += e * e
            if abs(e) > acc[EMAX, j, b]:
                acc[EMAX, j, b] = abs(e)
            d = delta[j, b] - delta_hat[j, b]
            acc[D2, j, b] += d * d
            if not first:
                acc[TV, j, b] += abs(tau[j, b] - acc[TP, j, b])
            acc[TP, j, b] = tau[j, b]
        for r in range(3):
            c = ee[r, b] - ee_des[r]
            cart[r, b] += c * c


hide_laws(globals())

if not TYPE_CHECKING:  # mypy checks the laws against their definitions above
    __getattr__ = looked_up(__name__)


def warm_up() -> None:
    """Load (or compile) the laws and the batch's laws now (`laws.warm_up` first: it puts the
    compiled dispatchers in their modules), as before a process forks workers."""
    laws.warm_up()
    ints, floats, ee = np.zeros((1, 3), dtype=np.int64), np.zeros((1, 15)), np.zeros(4)
    ee_positions(ints, floats, ee, np.zeros((1, 1)), np.zeros((3, 1)))
    one, three = np.zeros((1, 1)), np.zeros((3, 1))
    accumulate(
        True, (ints, floats, ee), one, np.zeros(1), three, np.zeros(3), one, one, one,
        np.ones(1, dtype=np.bool_), np.zeros((ACC_ROWS, 1, 1)), three.copy(),
    )  # fmt: skip
