"""The simulation's hot loop, generated once per joint count with every joint unrolled (private).

For a handful of joints the loop over joints costs as much as the arithmetic in it (tuple packing in
zip, list appends, index look-ups), so `advance(sim, count)` is written out for n joints, with one
local variable per joint: `q0, q1, q2`, ... The template below is the whole algorithm; `_expand`
repeats each line marked `{j}` once per joint. `Simulation.advance` calls the result, and
tests/test_simulation.py checks it against the vectorised laws of controllers/observer/plant.
"""

from __future__ import annotations

import functools
import math

import numpy as np

OBSERVER_BOUND = 1e100
"""An estimate beyond this [rad/s^2] means the observer diverged (its gains are far too high)."""

TEMPLATE = """
def advance(sim, count):
    if sim.diverged is not None:
        raise sim.diverged
    dt, uses_observer, inv_1u, n_sub, h, max_speed = sim._constants
    {all:(beta{j}, gamma{j}, width{j}, K{j}, alpha{j}, c2_{j}, c3_{j}, k1_{j}, k2_{j})} = sim._gains
    kds, p, pos_gains, cs, bs = sim._plant_constants
    {all:g{j}} = pos_gains
    {all:kd{j}} = kds
    {all:fc{j}} = cs
    {all:fv{j}} = bs
    rnea, aba = sim.model.rnea, sim.model.aba
    ref_q, ref_v, ref_a, waves = sim._ref_q, sim._ref_v, sim._ref_a, sim._waves
    append = sim.log.append
    {all:q{j}} = sim._q
    {all:v{j}} = sim._v
    {all:x{j}} = sim.x2_hat
    {all:d{j}} = sim.delta_hat
    k = sim.k
    stop = min(k + count, sim.config.steps)
    last = sim._last
    try:
        while k < stop:
            q_des = ref_q[k]
            {all:qd{j}} = q_des
            {all:vd{j}} = ref_v[k]
            {all:ad{j}} = ref_a[k]
            if uses_observer:
                {all:u{j}} = {all:d{j}}
            else:
                {all:u{j}} = {zeros}

            # 1. Controller (eq. 9 or 12): s = e_dot + beta e, a_cmd, then tau = rnea(q, v, a_cmd).
            ed{j} = v{j} - vd{j}
            s{j} = ed{j} + beta{j} * (q{j} - qd{j})
            # {block}
            if width{j} > 0.0:
                sw{j} = s{j} / width{j}
                sw{j} = 1.0 if sw{j} > 1.0 else (-1.0 if sw{j} < -1.0 else sw{j})
            else:
                sw{j} = 1.0 if s{j} > 0.0 else (-1.0 if s{j} < 0.0 else 0.0)
            # {end}
            ac{j} = ad{j} - beta{j} * ed{j} - gamma{j} * s{j} - K{j} * sw{j} - u{j}
            q_arr = array(({all:q{j}}))
            v_arr = array(({all:v{j}}))
            tau = rnea(q_arr, v_arr, array(({all:ac{j}}))).tolist()
            {all:t{j}} = tau

            # 2. True plant, semi-implicit Euler sub-steps with tau held:
            #    tau_eff = (tau - tau_d - f_r) / (1 + u) through the nominal aba (docs/letter.md §1).
            pq{j} = q{j}
            pv{j} = v{j}
            for i in range(n_sub):
                {all:w{j}} = waves[k * n_sub + i]
                if i:
                    q_arr = array(({all:pq{j}}))
                    v_arr = array(({all:pv{j}}))
                fr{j} = (fc{j} if pv{j} > 0.0 else (-fc{j} if pv{j} < 0.0 else 0.0)) + fv{j} * pv{j}
                te{j} = (t{j} - kd{j} * (w{j} + g{j} * copysign(abs(pq{j}) ** p, pq{j})) - fr{j}) * inv_1u
                {all:a{j}} = aba(q_arr, v_arr, array(({all:te{j}}))).tolist()
                pv{j} += h * a{j}
                pq{j} += h * pv{j}
            if not ({and:-max_speed < pv{j} < max_speed}):  # False for nan too
                sim._diverge((k + 1) * dt, [{all:pv{j}}])

            # 3. True lumped uncertainty: mean true acceleration minus a_nom = a_cmd.
            dl{j} = (pv{j} - v{j}) / dt - ac{j}
            # 4. Observer (eq. 4-5, sign fixed), explicit Euler on the measured v.
            e{j} = v{j} - x{j}
            xn{j} = x{j} + dt * (ac{j} + d{j})
            # {block}
            if e{j} > 0.0:
                xn{j} += k1_{j} * sqrt(e{j}) * (1.0 + alpha{j} * e{j})
                dn{j} = d{j} + k2_{j} * (0.5 + e{j} * (c2_{j} + c3_{j} * e{j}))
            elif e{j} < 0.0:
                m{j} = -e{j}
                xn{j} -= k1_{j} * sqrt(m{j}) * (1.0 + alpha{j} * m{j})
                dn{j} = d{j} - k2_{j} * (0.5 + m{j} * (c2_{j} + c3_{j} * m{j}))
            else:
                dn{j} = d{j}
            # {end}

            if not ({and:-BIG < dn{j} < BIG}):  # the observer blew up (False for nan too)
                if uses_observer:
                    sim._diverge_observer((k + 1) * dt, [{all:dn{j}}])
                # It only runs beside the SMC: restart it from the measured state, keep the run.
                {all:xn{j}} = {all:pv{j}}
                {all:dn{j}} = {zeros}
                sim.observer_restarts += 1
            last = (tau, ({all:dl{j}}), ({all:d{j}}), ({all:s{j}}))
            append((k * dt, {list:q{j}}, {list:qd{j}}, {list:t{j}}, {list:dl{j}}, {list:d{j}}, {list:s{j}}))
            {all:q{j}} = {all:pq{j}}
            {all:v{j}} = {all:pv{j}}
            {all:x{j}} = {all:xn{j}}
            {all:d{j}} = {all:dn{j}}
            k += 1
    finally:
        sim._q = [{all:q{j}}]
        sim._v = [{all:v{j}}]
        sim.x2_hat = [{all:x{j}}]
        sim.delta_hat = [{all:d{j}}]
        sim.k = k
        sim._last = last
"""


def _expand(template: str, n: int) -> str:
    """Write the template out for n joints.

    `{all:EXPR}` becomes "EXPR0, EXPR1, ..." (with a trailing comma when n == 1, so that it stays a
    tuple), `{list:EXPR}` the same without the trailing comma, and `{and:EXPR}` "EXPR0 and EXPR1
    and ..."; a line with a bare `{j}` is repeated once per
    joint, at its indentation; `{zeros}` becomes n zeros. Lines between `# {block}` and `# {end}` are
    repeated as a whole, once per joint (for per-joint if/else).
    """
    out: list[str] = []
    block: list[str] | None = None
    for line in template.splitlines():
        if line.strip() == "# {block}":
            block = []
            continue
        if line.strip() == "# {end}":
            for j in range(n):
                out.extend(b.replace("{j}", str(j)) for b in block or [])
            block = None
            continue
        line = line.replace("{zeros}", ", ".join(["0.0"] * n) + ("," if n == 1 else ""))
        while "{all:" in line or "{and:" in line or "{list:" in line:
            key = next(k for k in ("{all:", "{and:", "{list:") if k in line)
            start = line.index(key)
            depth, end = 0, start
            for end in range(start, len(line)):
                depth += {"{": 1, "}": -1}.get(line[end], 0)
                if depth == 0:
                    break
            expr = line[start + len(key) : end]
            if key == "{and:":
                items = " and ".join(expr.replace("{j}", str(j)) for j in range(n))
            elif key == "{list:":
                items = ", ".join(expr.replace("{j}", str(j)) for j in range(n))
            else:
                items = ", ".join(expr.replace("{j}", str(j)) for j in range(n)) + ("," if n == 1 else "")
            line = line[:start] + items + line[end + 1 :]
        if block is not None:
            block.append(line)
        elif "{j}" in line:
            out.extend(line.replace("{j}", str(j)) for j in range(n))
        else:
            out.append(line)
    return "\n".join(out)


@functools.cache
def advance_for(n: int):
    """The hot loop `advance(sim, count)` for an arm of n joints (built once per n)."""
    source = _expand(TEMPLATE, n)
    namespace = {"array": np.array, "copysign": math.copysign, "sqrt": math.sqrt, "BIG": OBSERVER_BOUND}
    exec(compile(source, f"<smc_core._kernel advance n={n}>", "exec"), namespace)
    return namespace["advance"]
