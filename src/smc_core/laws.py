"""The closed loop's arithmetic, written once: the sliding-mode laws, the true plant's extra terms and
the observer, for the single run, the batch and the live run alike.

Why this medium: for a handful of joints numpy's ~1 us per call dominates a step, and the previous
medium (a loop unrolled per joint count, generated as text and run with `exec`) was invisible to
tracebacks, lint and types. These functions are compiled by numba and work in place on packed
arrays with one column per variant (B = 1 for a single run, B variants for the batch):

    state  (8, n, B)   Q, V, X2 (the observer's x2_hat), DH (its delta_hat), NU (the super-twisting
                       law's integral term); the real arm's (`real_arm`): TA (the applied torque, the
                       actuator's state), VF (the filtered velocity), QMP (the last measured q); NaN
                       in TA and QMP: not set yet (the first step sets them)
    work   (14, n, B)  A (a_cmd), S (s), TAU (the commanded torque), TE (effective torque), ACC, DELTA,
                       Q0, V0, QD (q_des), EXT (an external torque on the true plant: a kick or a
                       push), NU0 (nu at the step's start), QM, VM (the measured q, v), TAP (the
                       applied torque)
    params (28, n, B)  the gains and plant terms, rows named below (built by `pack_params`)
    ref    (3, N, n)   q_des, v_des, a_des on the control instants

so that a call passes few arguments (numba's dispatch costs ~80 ns per array argument). A control
step is `measure`, `control`, the nominal rnea (on the measured state), then per plant sub-step
`plant_input`, the nominal aba and `integrate`, and last `observe`; `Simulation.advance` and
`BatchSimulation.step` are that sequence.
Measured with bench/bench_core.py (README "Speed"). The compiled code is cached on disk
(`cache=True`): the first run on a machine compiles for a few seconds, later ones load it.

The laws are compiled when one is first looked up (`laws.control`, say), not when this module is
imported (`jit.py` holds how, and numba's start-up): importing smc_core does not import numba.

Notation (docs/letter.md): s = e_dot + beta e with e = q - q_des; [x]^p = |x|^p sign(x).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from . import jit
from .jit import LAWS as _LAWS
from .jit import hide_laws, looked_up
from .jit import law as _law

OBSERVER_BOUND = 1e100
"""An estimate beyond this [rad/s^2] means the observer diverged (its gains are far too high)."""

# Rows of the state, work and params arrays.
Q, V, X2, DH, NU, TA, VF, QMP = range(8)
STATE_ROWS = 8
A, S, TAU, TE, ACC, DELTA, Q0, V0, QD, EXT, NU0, QM, VM, TAP = range(14)
WORK_ROWS = 14
(BETA, GAMMA, WIDTH, K, USES, KD, PGAIN, EXPONENT, COULOMB, VISCOUS, INV_1U, ALPHA, K1, K2,
 LAMBDA1, LAMBDA2_DT, SWITCHING, LAG, LIMIT, QSTEP, VEL, VALPHA, INV_DT, NOISE,
 POWER, PD, KP, KDV) = range(28)  # fmt: skip
PARAMS = ("beta", "gamma", "width", "K", "uses", "kd", "pgain", "exponent", "coulomb", "viscous",
          "inv_1u", "alpha", "k1", "k2", "lambda1", "lambda2_dt", "switching", "lag", "limit", "qstep",
          "vel", "valpha", "inv_dt", "noise", "power", "pd", "kp", "kdv")  # fmt: skip
"""The params rows, in order (see `pack_params`)."""
SWITCHINGS = {"sign": 0.0, "tanh": 1.0, "fraction": 2.0}
"""The switching functions psi(s) a law can use, by name, as the SWITCHING param holds them."""
ROW_BLOCKS = ("q", "q_des", "tau", "delta", "delta_hat", "s", "tau_ext", "v", "x2", "nu")
"""The blocks of n values of a log row after t, in the order `observe` writes them (RunLog's)."""
REAL_BLOCKS = ("q_meas", "dq_meas", "tau_applied")
"""The blocks a row of a run on the real arm adds (`real_arm`): what the controllers measured and
the torque the plant received."""


@_law
def _check(state, params, work) -> None:
    """The compiled code does not check bounds: refuse arrays of the wrong shapes here, in words."""
    n, B = state.shape[1], state.shape[2]
    if state.shape[0] != STATE_ROWS or params.shape[0] != len(PARAMS) or work.shape[0] != WORK_ROWS:
        raise ValueError("laws: state, params and work need STATE_ROWS, len(PARAMS) and WORK_ROWS rows")
    if params.shape[1] != n or params.shape[2] != B or work.shape[1] != n or work.shape[2] != B:
        raise ValueError("laws: state, params and work need the same (n, B)")


@_law
def switch(s: float, width: float, kind: float = 0.0) -> float:
    """The switching function psi(s): with kind 0, sign(s) when width == 0 (the letter's choice),
    else the boundary layer sat(s / width); kind 1, tanh(s / width); kind 2, s / (|s| + width)."""
    if kind == 1.0:
        return math.tanh(s / width)
    if kind == 2.0:
        return s / (abs(s) + width)
    if width > 0.0:
        x = s / width
        return 1.0 if x > 1.0 else (-1.0 if x < -1.0 else x)
    return 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)


@_law
def psi1(e: float, alpha: float) -> float:
    """The observer's Psi1(e) = [e]^1/2 + alpha [e]^3/2 (eq. 5)."""
    m = abs(e)
    r = math.sqrt(m) * (1.0 + alpha * m)
    return r if e > 0.0 else (-r if e < 0.0 else 0.0)


@_law
def psi2(e: float, alpha: float) -> float:
    """Psi2(e) = 1/2 [e]^0 + 2 alpha e + 3/2 alpha^2 [e]^2 (eq. 5; = Psi1' Psi1)."""
    m = abs(e)
    r = 0.5 + m * (2.0 * alpha + 1.5 * alpha * alpha * m)
    return r if e > 0.0 else (-r if e < 0.0 else 0.0)


@_law
def measure(noise, state, params, work):
    """Step 0, what the controllers read (`real_arm`): QM and VM from the true Q and V,

        q_meas = round((q + sigma w) / step) step      (step = 0: no encoder; w: `noise`, (n,))
        v_meas = v | (q_meas - q_meas_prev) / dt | that difference through a first-order low-pass

    (VEL 0, 1, 2; VALPHA the low-pass's coefficient). The first step's difference, with no previous
    measurement, is the true v (the arm starts at rest). With every effect off, QM = Q and VM = V
    exactly."""
    _check(state, params, work)
    n, B = state.shape[1], state.shape[2]
    if noise.shape[0] != n:
        raise ValueError("laws.measure: noise is (n,)")
    for j in range(n):
        for b in range(B):
            q = state[Q, j, b] + params[NOISE, j, b] * noise[j]
            step = params[QSTEP, j, b]
            if step > 0.0:
                q = round(q / step) * step
            v = state[V, j, b]
            mode = params[VEL, j, b]
            if mode > 0.0:
                prev = state[QMP, j, b]
                diff = v if prev != prev else (q - prev) * params[INV_DT, j, b]
                if mode > 1.0:
                    vf = state[VF, j, b]
                    diff = vf + params[VALPHA, j, b] * (diff - vf) if prev == prev else diff
                    state[VF, j, b] = diff
                v = diff
            state[QMP, j, b] = q
            work[QM, j, b] = q
            work[VM, j, b] = v


@_law
def control(k, ref, state, params, work):
    """Step 1, the sliding-mode laws' commanded acceleration (the torque is then rnea(q, v, a_cmd)):

        a_cmd = a_des - beta e_dot - Gamma s - K psi(s) - lambda1 |s|^1/2 psi(s) - nu - uses delta_hat
        nu += dt lambda2 psi(s)

    with K = delta + rho and uses = 0 for the conventional SMC (eq. 12), K = rho and uses = 1 for
    the USOSMO-SMC (eq. 9) (their reaching law: Gamma = 0 for the constant rate, and K |s|^a in
    place of K for the power rate, POWER = a > 0), and K = 0 with lambda1, lambda2 > 0 for the
    super-twisting SMC; PD = 1 for the computed-torque PD, a_cmd = a_des - KDV e_dot - KP e (s is
    still the letter's, for the readouts)
    (Levant's second-order algorithm on the letter's s: continuous, nu integrates psi(s)). Writes A
    and S, and keeps q, v, nu of the step's start in Q0, V0, NU0 and the step's q_des in QD. The law
    reads the measured QM and VM (`measure`); Q0 and V0 keep the truth.
    """
    _check(state, params, work)
    n, B = state.shape[1], state.shape[2]
    if not (0 <= k < ref.shape[1] and ref.shape[0] == 3 and ref.shape[2] == n):
        raise ValueError("laws.control: the reference is (3, N, n) and k one of its N instants")
    for j in range(n):
        q_des, v_des, a_des = ref[0, k, j], ref[1, k, j], ref[2, k, j]
        for b in range(B):
            q, v = work[QM, j, b], work[VM, j, b]
            beta = params[BETA, j, b]
            e_dot = v - v_des
            s = e_dot + beta * (q - q_des)
            psi = switch(s, params[WIDTH, j, b], params[SWITCHING, j, b])
            nu = state[NU, j, b]
            gain = params[K, j, b]
            if params[POWER, j, b] > 0.0:  # the power rate reaching law: K |s|^a psi(s)
                gain = gain * abs(s) ** params[POWER, j, b]
            if params[PD, j, b] > 0.0:  # the computed-torque PD: no surface, no switching
                work[A, j, b] = a_des - params[KDV, j, b] * e_dot - params[KP, j, b] * (q - q_des)
            else:
                work[A, j, b] = (
                    a_des
                    - beta * e_dot
                    - params[GAMMA, j, b] * s
                    - (gain + params[LAMBDA1, j, b] * math.sqrt(abs(s))) * psi
                    - nu
                    - params[USES, j, b] * state[DH, j, b]
                )
            state[NU, j, b] = nu + params[LAMBDA2_DT, j, b] * psi
            work[NU0, j, b] = nu
            work[S, j, b] = s
            work[Q0, j, b] = state[Q, j, b]
            work[V0, j, b] = state[V, j, b]
            work[QD, j, b] = q_des


@_law
def plant_input(wave, tau, cmd, state, params, work):
    """Step 2, per sub-step: TE = (tau_a + tau_ext - tau_d - f_r) / (1 + u), the torque that gives the
    true q'' through the nominal aba (docs/letter.md §1), with tau_d = k_d (wave + g [q]^p),
    f_r = coulomb sign(v) + viscous v and tau_ext the external torque in EXT (0 unless kicked or
    pushed: it acts on the true plant only, and the controller does not know it). `wave` is the
    disturbance's time part now, (n,); `tau` the torque rnea gave, (n,) or (n, B) (kept in TAU);
    `cmd` the command reaching the actuator (`tau` itself, or `tau` of `delay` steps ago).

    The actuator (`real_arm`): tau_a follows cmd through a first-order lag, exact over the
    sub-step (LAG = 1 - exp(-h / tau_lag); 1: no lag, tau_a = cmd), and is clipped at +-LIMIT (inf:
    none); it is the actuator's state TA and is kept in TAP."""
    _check(state, params, work)
    n, B = state.shape[1], state.shape[2]
    if wave.shape[0] != n or tau.size != n * B or cmd.size != n * B:
        raise ValueError("laws.plant_input: wave is (n,), tau and cmd (n,) or (n, B)")
    tau2, cmd2 = tau.reshape(n, -1), cmd.reshape(n, -1)
    for j in range(n):
        for b in range(B):
            work[TAU, j, b] = tau2[j, b]
            applied = cmd2[j, b]
            lag, ta = params[LAG, j, b], state[TA, j, b]
            if lag < 1.0 and ta == ta:  # (NaN: the first step, the motor holds the first command)
                applied = ta + lag * (applied - ta)
            limit = params[LIMIT, j, b]
            applied = min(max(applied, -limit), limit)
            state[TA, j, b] = applied
            work[TAP, j, b] = applied
            q, v = state[Q, j, b], state[V, j, b]
            sign_v = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
            friction = params[COULOMB, j, b] * sign_v + params[VISCOUS, j, b] * v
            position = params[PGAIN, j, b] * math.copysign(abs(q) ** params[EXPONENT, j, b], q)
            tau_d = params[KD, j, b] * (wave[j] + position)
            work[TE, j, b] = (applied + work[EXT, j, b] - tau_d - friction) * params[INV_1U, j, b]


@_law
def integrate(state, acc, h, max_speed) -> bool:
    """Step 2, per sub-step: semi-implicit Euler, v += h acc then q += h v, with the acceleration
    aba gave, (n,) or (n, B); False if some |v| reached max_speed (or is not finite)."""
    n, B = state.shape[1], state.shape[2]
    if acc.size != n * B:
        raise ValueError("laws.integrate: acc is (n,) or (n, B)")
    acc2 = acc.reshape(n, -1)
    ok = True
    for j in range(n):
        for b in range(B):
            v = state[V, j, b] + h * acc2[j, b]
            state[V, j, b] = v
            state[Q, j, b] += h * v
            if not -max_speed < v < max_speed:
                ok = False
    return ok


@_law
def observe(state, params, work, dt, t, row) -> bool:
    """Steps 3 and 4: the step's true lumped uncertainty into DELTA, and the observer's explicit-Euler
    step on the measured v of the step's start (VM, `measure`; eq. 4-5, with the sign of pi2 fixed):

        delta = (v_next - v) / dt - a_cmd      (the mean true acceleration minus the nominal one)
        e = v - x2_hat
        x2_hat += dt (a_cmd + delta_hat) + k1 Psi1(e),   delta_hat += k2 Psi2(e)

    with k1 = dt pi1 and k2 = dt pi2. False if an estimate left OBSERVER_BOUND (or is not finite).
    A single run (B = 1) passes its log row, 1 + 10n floats, to fill: t (the step's time), then per
    ROW_BLOCKS the step's start q, q_des, tau, delta, the delta_hat the controller used, s, the
    external torque, and v, x2_hat and nu at the step's start (from which the run can resume); a
    row of 1 + 13n floats adds REAL_BLOCKS: the measured q and v and the applied torque.
    """
    _check(state, params, work)
    n, B = state.shape[1], state.shape[2]
    real = row.shape[0] == 1 + 13 * n
    if row.shape[0] and (B != 1 or not (real or row.shape[0] == 1 + 10 * n)):
        raise ValueError("laws.observe: a log row is for one variant, 1 + 10n (or 13n) floats")
    ok = True
    if row.shape[0]:
        row[0] = t
    for j in range(n):
        for b in range(B):
            v0, a_cmd = work[V0, j, b], work[A, j, b]
            delta = (state[V, j, b] - v0) / dt - a_cmd
            work[DELTA, j, b] = delta
            if row.shape[0]:
                row[1 + j] = work[Q0, j, b]
                row[1 + n + j] = work[QD, j, b]
                row[1 + 2 * n + j] = work[TAU, j, b]
                row[1 + 3 * n + j] = delta
                row[1 + 4 * n + j] = state[DH, j, b]
                row[1 + 5 * n + j] = work[S, j, b]
                row[1 + 6 * n + j] = work[EXT, j, b]
                row[1 + 7 * n + j] = v0
                row[1 + 8 * n + j] = state[X2, j, b]
                row[1 + 9 * n + j] = work[NU0, j, b]
                if real:
                    row[1 + 10 * n + j] = work[QM, j, b]
                    row[1 + 11 * n + j] = work[VM, j, b]
                    row[1 + 12 * n + j] = work[TAP, j, b]
            e = work[VM, j, b] - state[X2, j, b]
            alpha = params[ALPHA, j, b]
            state[X2, j, b] += dt * (a_cmd + state[DH, j, b]) + params[K1, j, b] * psi1(e, alpha)
            dh = state[DH, j, b] + params[K2, j, b] * psi2(e, alpha)
            state[DH, j, b] = dh
            if not -OBSERVER_BOUND < dh < OBSERVER_BOUND:
                ok = False
    return ok


hide_laws(globals())  # looked up, they are compiled (module __getattr__ below)

if not TYPE_CHECKING:  # mypy checks the laws against their definitions above
    __getattr__ = looked_up(__name__)


def __dir__() -> list[str]:
    return sorted({*globals(), *(name for name, fn in _LAWS.items() if fn.__module__ == __name__)})


def pack_params(columns: dict[str, np.ndarray], n: int, B: int) -> np.ndarray:
    """The params array from, per name of PARAMS, a number, n values (one per joint, the same for
    every variant) or an (n, B) array."""
    out = np.empty((len(PARAMS), n, B))
    for i, name in enumerate(PARAMS):
        x = np.asarray(columns[name], dtype=float)
        out[i] = x[:, None] if x.ndim == 1 else x
    return out


def params_for(n: int, B: int = 1, **values) -> np.ndarray:
    """A params array with the named rows set and the others neutral (0; inv_1u, lag 1; limit inf):
    for calling one law on its own (the public functions of controllers, observer and plant do)."""
    columns: dict[str, object] = {name: 0.0 for name in PARAMS}
    columns.update(inv_1u=1.0, lag=1.0, limit=math.inf)
    columns.update(values)
    return pack_params(columns, n, B)  # type: ignore[arg-type]


def columns(x, n: int) -> np.ndarray:
    """Values of shape (..., n) as the laws' (n, B) columns (B = the product of the leading shape)."""
    return np.asarray(x, dtype=float).reshape(-1, n).T


def warm_up() -> None:
    """Import numba and load (or compile) every law now (`jit.starting`): a process that forks
    workers does it once, before; a single run, before it starts."""
    with jit.starting():
        state, params, work = np.zeros((STATE_ROWS, 1, 1)), params_for(1), np.zeros((WORK_ROWS, 1, 1))
        measure(np.zeros(1), state, params, work)
        control(0, np.zeros((3, 1, 1)), state, params, work)
        plant_input(np.zeros(1), np.zeros(1), np.zeros(1), state, params, work)
        integrate(state, np.zeros(1), 1e-3, 1.0)
        observe(state, params, work, 1e-3, 0.0, np.zeros(11))
        observe(state, params, work, 1e-3, 0.0, np.zeros(14))
