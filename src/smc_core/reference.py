"""The joint reference a run tracks: the task sampled on the control instants (from IK, or given
per joint). Made by `simulation.make_reference`; shared by the single run, the batch and the live run.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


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
