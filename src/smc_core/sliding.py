"""The sliding variable of letter eq. (7), shared by controllers, metrics and plots."""

from __future__ import annotations

import numpy as np


def sliding_surface(e: np.ndarray, e_dot: np.ndarray, beta: float | np.ndarray) -> np.ndarray:
    """Letter eq. (7): s = e_dot + beta e, with e = q - q_des [rad] and e_dot = v - v_des [rad/s]."""
    return np.asarray(e_dot, dtype=float) + beta * np.asarray(e, dtype=float)
