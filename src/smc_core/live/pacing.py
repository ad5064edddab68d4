"""Pacing a simulation to wall-clock time x speed."""

from __future__ import annotations

import math


def steps_due(wall_elapsed: float, sim_elapsed: float, dt: float, speed: float, max_lag: float = 0.25) -> int:
    """Control steps to take now so that simulated time keeps up with wall time x speed.

    `wall_elapsed` [s] is the wall time since the pacing anchor and `sim_elapsed` [s] the simulated
    time since then. Returns -1 when the simulation is more than `max_lag` simulated seconds behind:
    the machine cannot keep up, and the caller re-anchors instead of racing to catch up.
    """
    if speed == math.inf:
        return 1 << 30
    behind = speed * wall_elapsed - sim_elapsed
    if behind > max_lag * max(speed, 1.0):
        return -1
    return max(0, int(behind / dt + 1e-9))
