<?xml version="1.0"?>
<!--
  arm3: the default arm of smc-lab, a yaw-pitch-pitch 3-DOF industrial arm sized for the letter's task.

  Joint 1 (yaw) turns about the vertical z axis; joints 2 and 3 (pitch) turn about parallel horizontal
  y axes; gravity is -z. At q = 0 the upper arm points straight up and the forearm straight forward
  (+x), so the end-effector link `ee` sits at (0.55, 0, 1.25) m.

  Inertial values are those of shared/spec/paper-notes.md section 5 (the letter's own robot parameters
  are not published). Visual geometry is primitives only (no mesh files), so it renders anywhere.
-->
<robot name="arm3">
  <material name="base_grey"><color rgba="0.25 0.27 0.30 1.0"/></material>
  <material name="column_blue"><color rgba="0.16 0.38 0.70 1.0"/></material>
  <material name="arm_orange"><color rgba="0.93 0.55 0.14 1.0"/></material>
  <material name="joint_dark"><color rgba="0.12 0.12 0.14 1.0"/></material>
  <material name="tool_red"><color rgba="0.85 0.18 0.18 1.0"/></material>

  <link name="base">
    <visual>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.16" length="0.08"/></geometry>
      <material name="base_grey"/>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="column"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="500" velocity="5"/>
  </joint>

  <link name="column">
    <inertial>
      <origin xyz="0 0 0.35" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="0.4244" ixy="0" ixz="0" iyy="0.4244" iyz="0" izz="0.032"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.39" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.62"/></geometry>
      <material name="column_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.70" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.085" length="0.20"/></geometry>
      <material name="joint_dark"/>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="column"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0.70" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="500" velocity="5"/>
  </joint>

  <link name="upper_arm">
    <inertial>
      <origin xyz="0 0 0.275" rpy="0 0 0"/>
      <mass value="8.0"/>
      <inertia ixx="0.20167" ixy="0" ixz="0" iyy="0.20167" iyz="0" izz="0.010"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.275" rpy="0 0 0"/>
      <geometry><box size="0.09 0.09 0.47"/></geometry>
      <material name="arm_orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.55" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.07" length="0.16"/></geometry>
      <material name="joint_dark"/>
    </visual>
  </link>

  <joint name="joint3" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0 0 0.55" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="500" velocity="5"/>
  </joint>

  <link name="forearm">
    <inertial>
      <origin xyz="0.35 0 0" rpy="0 0 0"/>
      <mass value="8.0"/>
      <inertia ixx="0.0064" ixy="0" ixz="0" iyy="0.20167" iyz="0" izz="0.20167"/>
    </inertial>
    <visual>
      <origin xyz="0.27 0 0" rpy="0 0 0"/>
      <geometry><box size="0.46 0.075 0.075"/></geometry>
      <material name="arm_orange"/>
    </visual>
    <visual>
      <origin xyz="0.52 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.03" length="0.06"/></geometry>
      <material name="tool_red"/>
    </visual>
  </link>

  <joint name="ee_joint" type="fixed">
    <parent link="forearm"/>
    <child link="ee"/>
    <origin xyz="0.55 0 0" rpy="0 0 0"/>
  </joint>

  <link name="ee"/>
</robot>
