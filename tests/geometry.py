"""Test helper: where a world point lands in a camera's picture."""

from __future__ import annotations

import numpy as np


def project(point, position, look_at, aspect, fov):
    """Normalised device coordinates of a world point for a camera with z up."""
    forward = np.subtract(look_at, position)
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    d = np.subtract(point, position)
    depth = d @ forward
    tan_v = np.tan(fov / 2)
    return (d @ right) / (depth * tan_v * aspect), (d @ up) / (depth * tan_v)
