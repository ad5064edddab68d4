"""The drawn arms' joint frames, posed without yourdfpy's scene graph, sit where yourdfpy puts them."""

from __future__ import annotations

import numpy as np
import pytest
import viser
import yourdfpy
from viser import transforms as tf
from viser.extras import ViserUrdf

from app.scene import load_urdf
from app.urdf_pose import JointPoser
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
