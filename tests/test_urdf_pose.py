"""The drawn arms' joint frames, posed without yourdfpy's scene graph, sit where yourdfpy puts them."""

from __future__ import annotations

import numpy as np
import pytest
import viser
import yourdfpy
from viser import transforms as tf
from viser.extras import ViserUrdf

from app.scene.arms import load_urdf
from app.scene.urdf_pose import JointPoser
from smc_core import robots


@pytest.fixture(scope="module")
def server():
    s = viser.ViserServer(port=0, verbose=False)
    yield s
    s.stop()


# A prismatic joint and unaligned axes, which no named arm has. (The prismatic axis is a unit one,
# as URDF asks: yourdfpy slides by q times the axis as written, pinocchio along the unit axis.)
SLIDER = """<robot name="slider">
  <link name="base"><visual><geometry><box size="0.1 0.1 0.1"/></geometry></visual></link>
  <link name="carriage"><visual><geometry><box size="0.1 0.1 0.1"/></geometry></visual></link>
  <link name="arm"><visual><geometry><box size="0.1 0.1 0.1"/></geometry></visual></link>
  <joint name="slide" type="prismatic">
    <parent link="base"/><child link="carriage"/>
    <origin xyz="0.1 0.2 0.3" rpy="0.3 -0.5 0.7"/><axis xyz="0.6 0 0.8"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
  <joint name="turn" type="revolute">
    <parent link="carriage"/><child link="arm"/>
    <origin xyz="0 0 0.2" rpy="-0.2 0.4 0.1"/><axis xyz="0 1 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
</robot>
"""


@pytest.mark.parametrize("name", ["arm3", "ur5", "slider"])
def test_every_joint_frame_matches_yourdfpy(server, name, tmp_path):
    """Drawn as the scene draws an arm, for random configurations (and a repeated one, which sends
    nothing) and back to zero, each joint frame's rotation and position equal yourdfpy's
    parent-to-child transform, fixed joints included (a prismatic joint and unaligned axes: the
    slider)."""
    if name == "slider":
        path = tmp_path / "slider.urdf"
        path.write_text(SLIDER)
    else:
        path = robots.load_model(robots.get(name)).path
    drawn = ViserUrdf(server, load_urdf(path), root_node_name=f"/{name}")
    poser = JointPoser(drawn)
    assert poser.exact
    assert len(drawn._joint_frames) == len(drawn._joint_map_values) >= 2  # (the frames are there)
    reference = yourdfpy.URDF.load(str(path), load_meshes=False, build_collision_scene_graph=False)
    rng = np.random.default_rng(0)
    n = len(reference.actuated_joint_names)
    for cfg in (*rng.uniform(-2.5, 2.5, (4, n)), np.zeros(n)):
        poser.pose(cfg)
        poser.pose(cfg)  # (the same values again: the frames stay)
        reference.update_cfg(cfg)
        for joint, frame in zip(drawn._joint_map_values, drawn._joint_frames):
            T = reference.get_transform(joint.child, joint.parent)
            want = tf.SO3.from_matrix(T[:3, :3]).wxyz
            assert np.allclose(frame.wxyz, want, atol=1e-9) or np.allclose(frame.wxyz, -want, atol=1e-9)
            assert np.allclose(frame.position, T[:3, 3], atol=1e-9), joint.name


def _world_position(server, name: str) -> np.ndarray:
    """Where the scene node `name` is drawn: its ancestors' poses composed, from the root down."""
    nodes = server.scene._handle_from_node_name
    parts = name.strip("/").split("/")
    T = tf.SE3.identity()
    for k in range(1, len(parts) + 1):
        node = nodes.get("/" + "/".join(parts[:k]))
        if node is not None:
            T = T @ tf.SE3.from_rotation_and_translation(
                tf.SO3(np.asarray(node.wxyz)), np.asarray(node.position)
            )
    return T.translation()


@pytest.mark.parametrize("name", list(robots.ROBOTS))
def test_the_grab_handle_rides_on_the_end_effector(server, name):
    """Every named arm's grab handle hangs from its end effector's drawn frame (the arm moves it, it
    is sent no pose of its own) and is drawn where pinocchio puts the end effector."""
    from app.scene.arms import Drawing, _Arm

    model = robots.load_model(robots.get(name))
    drawing = Drawing(load_urdf(model.path), model.joint_names, model.lock, model.ee_frame)
    arm = _Arm(server, drawing, "smc", 1.0, 1.0)
    try:
        assert arm.grab_rides and arm.grab.name.endswith("/grab") and arm.grab.name != "/smc/grab"
        rng = np.random.default_rng(1)
        for q in rng.uniform(-2.0, 2.0, (3, model.n)):
            arm.poser.pose(np.array([q[i] if i is not None else x for i, x in zip(arm.index, arm.locked)]))
            drawn = _world_position(server, arm.grab.name) - arm.offset
            np.testing.assert_allclose(drawn, model.ee_position(q), atol=1e-9, err_msg=name)
    finally:
        arm.remove()


def test_an_end_effector_the_urdf_draws_no_frame_for_keeps_a_grab_handle_of_its_own(server, tmp_path):
    """An end effector at the root link (no joint frame to hang from) gets a grab handle placed in
    the arm's frame, which the scene moves at each frame, as before; a link is found by its name
    or by its joint's."""
    from app.scene.arms import Drawing, _Arm
    from app.scene.urdf_pose import link_frame

    path = tmp_path / "slider.urdf"
    path.write_text(SLIDER)
    drawing = Drawing(load_urdf(path), ("slide", "turn"), {}, "base")
    arm = _Arm(server, drawing, "usosmo", 1.0, 1.0)
    try:
        assert not arm.grab_rides and arm.grab.name == "/usosmo/grab"
        assert link_frame(arm.urdf, "base") is None and link_frame(arm.urdf, "no such link") is None
        assert link_frame(arm.urdf, "arm") is link_frame(arm.urdf, "turn") is not None
    finally:
        arm.remove()
