"""Posing a drawn arm from its joint values without rebuilding yourdfpy's scene graph.

`ViserUrdf.update_cfg` recomputes every link's transform through yourdfpy's (trimesh's) scene graph
and assigns every joint frame's rotation and position, fixed joints included: in the shared
dashboard that was a quarter of the server's CPU (bench_dashboard.py --profile). A joint frame's
pose is its origin times its motion, T = T_origin · R(axis, q) for a revolute joint and
T_origin · Trans(axis q) for a prismatic one (yourdfpy's own formula), so `JointPoser` computes the
moving joints' frames alone, and assigns a frame only when its joint's value changed. A URDF with
mimic joints or other joint types is posed by `update_cfg`, as before.

A revolute joint's rotation is its origin's quaternion times the turn by q (a few multiplications,
no matrix), and it is sent as viser's own setter sends it, without the setter's cast and numpy
tolerance check, which cost more than the message (bench/bench_pose.py: about 45 µs per pose of the
arm3, 450 µs with `SO3.from_matrix` and the setters, 1,100 µs through `update_cfg`).

It reads two attributes of viser 1.1's ViserUrdf (`_joint_map_values`, `_joint_frames`: the frame
of each joint, in order), its `_scale`, and a frame handle's `_impl` (its pose and its scene's
`_queue_scene_message`); pyproject pins viser to 1.1, and tests/test_urdf_pose.py checks the frames
against yourdfpy's transforms.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from viser import _messages
from viser import transforms as tf
from viser.extras import ViserUrdf

MOVING = ("revolute", "continuous", "prismatic")


class _Joint(NamedTuple):
    frame: Any  # its viser frame handle
    revolute: bool
    axis: tuple[float, float, float]  # unit
    origin: tuple[float, float, float, float]  # its origin's rotation, a unit quaternion (w, x, y, z)
    position: tuple[float, float, float]  # its origin's position [m], scaled
    slide: tuple[float, float, float]  # (prismatic) its axis in its parent's frame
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
                    _floats(axis),
                    _floats(tf.SO3.from_matrix(origin[:3, :3]).wxyz),
                    _floats(origin[:3, 3] * scale),
                    _floats(origin[:3, :3] @ axis * scale),
                    actuated.index(joint.name),
                )
            )
            self._last.append(0.0)  # (where update_cfg put it)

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
            if joint.revolute:  # origin · (the turn by q about the axis), as quaternions
                c, s = math.cos(0.5 * q), math.sin(0.5 * q)
                x, y, z = joint.axis
                _orient(joint.frame, _product(joint.origin, (c, s * x, s * y, s * z)))
            else:
                (px, py, pz), (dx, dy, dz) = joint.position, joint.slide
                place(joint.frame, (px + q * dx, py + q * dy, pz + q * dz))


def link_frame(urdf: ViserUrdf, name: str) -> Any | None:
    """The drawn frame at the origin of the link `name`, or of the joint `name` (at its child
    link's origin, as pinocchio places a joint's frame): the frame of the joint whose child that link
    is. None for the root link, or a name the URDF does not hold. A node added under it moves with the
    arm, with no message of its own."""
    for joint, frame in zip(urdf._joint_map_values, urdf._joint_frames):
        if name in (joint.child, joint.name):
            return frame
    return None


def _orient(frame: Any, wxyz: tuple[float, float, float, float]) -> None:
    """`frame.wxyz = wxyz` without viser's checks (a cast, a tolerance comparison with numpy: twice
    the cost of the message), which `pose` does not need: it sends a rotation only when its joint
    moved, and a unit quaternion by construction."""
    impl = frame._impl
    if impl.removed:
        return  # (as viser's setter refuses: a message would draw the removed frame again)
    impl.wxyz[:] = wxyz  # (what the handle reads back)
    impl.api._queue_scene_message(_messages.SetOrientationMessage(impl.name, wxyz))


def place(frame: Any, position: tuple[float, float, float]) -> None:
    """`frame.position = position`, as `_orient` does it (the scene's targets move at every frame
    too: viser's setter cost them 0.1 ms each)."""
    impl = frame._impl
    if impl.removed:
        return
    impl.position[:] = position
    impl.api._queue_scene_message(_messages.SetPositionMessage(impl.name, position))


def _floats(values: Any) -> Any:
    return tuple(float(v) for v in values)


def _product(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, float, float, float]:
    """The Hamilton product a·b of two quaternions (w, x, y, z): the rotation b, then a."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )
