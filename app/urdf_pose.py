"""Posing a drawn arm from its joint values without rebuilding yourdfpy's scene graph.

`ViserUrdf.update_cfg` recomputes every link's transform through yourdfpy's (trimesh's) scene graph
and assigns every joint frame's rotation and position, fixed joints included: in the shared
dashboard that was a quarter of the server's CPU (bench_dashboard.py --profile). A joint frame's
pose is its origin times its motion, T = T_origin · R(axis, q) for a revolute joint and
T_origin · Trans(axis q) for a prismatic one (yourdfpy's own formula), so `JointPoser` computes the
moving joints' frames alone, and assigns a frame only when its joint's value changed. A URDF with
mimic joints or other joint types is posed by `update_cfg`, as before.

It reads two attributes of viser 1.1's ViserUrdf (`_joint_map_values`, `_joint_frames`: the frame
of each joint, in order) and its `_scale`; pyproject pins viser to 1.1, and
tests/test_urdf_pose.py checks the frames against yourdfpy's transforms.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from viser import transforms as tf
from viser.extras import ViserUrdf

MOVING = ("revolute", "continuous", "prismatic")


class _Joint(NamedTuple):
    frame: Any  # its viser frame handle
    revolute: bool
    axis: np.ndarray
    rotation: np.ndarray  # of its origin, (3, 3)
    position: np.ndarray  # of its origin [m], scaled
    slot: int  # its place in the configuration vector (the actuated joints, in yourdfpy's order)


class JointPoser:
    """The moving joint frames of one drawn arm, posed from a configuration."""

    def __init__(self, urdf: ViserUrdf) -> None:
        self._urdf = urdf
        joints, frames = urdf._joint_map_values, urdf._joint_frames
        actuated = list(urdf._urdf.actuated_joint_names)
        self.exact = all(j.mimic is None and (j.type in MOVING or j.type == "fixed") for j in joints)
        """False when the URDF needs yourdfpy's update_cfg (mimic joints, floating or planar joints)."""
        self._joints: list[_Joint] = []
        self._last: list[float] = []
        if not self.exact:
            return
        # ViserUrdf adds the joint frames at the origin and leaves them for update_cfg to place: one
        # call here puts every frame where it belongs (the fixed ones for good), then only the
        # moving joints are posed.
        urdf.update_cfg(np.zeros(len(actuated)))
        scale = float(urdf._scale)
        for joint, frame in zip(joints, frames):
            if joint.type == "fixed":
                continue  # (placed by the update_cfg above)
            origin = np.eye(4) if joint.origin is None else np.asarray(joint.origin, dtype=float)
            axis = np.array([1.0, 0.0, 0.0]) if joint.axis is None else np.asarray(joint.axis, dtype=float)
            axis = axis / np.linalg.norm(axis)
            self._joints.append(
                _Joint(
                    frame,
                    joint.type != "prismatic",
                    axis,
                    origin[:3, :3].copy(),
                    origin[:3, 3] * scale,
                    actuated.index(joint.name),
                )
            )
            self._last.append(0.0)  # (where update_cfg put it)
        self._scale = scale

    def pose(self, configuration: np.ndarray) -> None:
        """Move the arm to `configuration` (the actuated joints' values, yourdfpy's order)."""
        if not self.exact:
            self._urdf.update_cfg(configuration)
            return
        for k, joint in enumerate(self._joints):
            q = float(configuration[joint.slot])
            if q == self._last[k]:
                continue  # (its frame is where it was: no message)
            self._last[k] = q
            if joint.revolute:
                joint.frame.wxyz = tf.SO3.from_matrix(joint.rotation @ _rotation(joint.axis, q)).wxyz
            else:
                joint.frame.position = joint.position + joint.rotation @ joint.axis * (q * self._scale)


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """The rotation by `angle` [rad] about the unit `axis` (Rodrigues)."""
    x, y, z = axis
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)
