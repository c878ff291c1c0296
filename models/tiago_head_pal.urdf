<?xml version='1.0' encoding='utf-8'?>
<robot name="tiago_head_pal">
  <!-- PAL Robotics TIAGo head as PAL describes it (tiago_description, tiago.urdf, as packaged in example-robot-data 6.0.0): torso_lift_link -> head_1_joint -> head_2_joint, with the Xtion camera links on fixed joints of head_2_link; inertials, limits and joint dynamics verbatim, meshes removed. Dynamically identical to tiago.urdf reduced to the two head joints. -->
  <!-- In lpvkit: the plant of the paper's Gazebo runs (paper-notes, "The paper's plant"), not a design model. robot-urdf lumps the links on fixed joints (the Xtion and its frames) into head_2_link, as Gazebo's URDF import does: with base torso_lift_link and tip head_2_link (those of designs/tiago_head.toml) the tilt body weighs 0.88493 kg (lpv-sim/tests/plant.rs checks mass and CoM against a hand computation). Used by the [plant] sections of scenarios/pal_*.toml and by the paper-like world of `lpvkit reproduce`. -->
  <link name="torso_lift_link" />
  <link name="head_1_link">
    <inertial>
      <origin rpy="0.00000 0.00000 0.00000" xyz="-0.00508 0.00237 0.07229" />
      <mass value="0.62220" />
      <inertia ixx="0.00119200000" ixy="-0.00000700000" ixz="0.00009600000" iyy="0.00140200000" iyz="0.00000400000" izz="0.00088900000" />
    </inertial>
  </link>
  <link name="head_2_link">
    <inertial>
      <origin rpy="0.00000 0.00000 0.00000" xyz="0.04700 0.05542 0.00022" />
      <mass value="0.66123" />
      <inertia ixx="0.00462000000" ixy="0.00068900000" ixz="0.00000600000" iyy="0.00486100000" iyz="0.00000600000" izz="0.00313200000" />
    </inertial>
  </link>
  <joint name="head_1_joint" type="revolute">
    <parent link="torso_lift_link" />
    <child link="head_1_link" />
    <origin rpy="0 0 0" xyz="0.182 0.0 0.0" />
    <axis xyz="0 0 1" />
    <limit effort="5.197" lower="-1.308996939" upper="1.308996939" velocity="3.0" />
    <dynamics damping="0.5" friction="1.0" />
    <safety_controller k_position="20" k_velocity="20" soft_lower_limit="-1.238996939" soft_upper_limit="1.238996939" />
  </joint>
  <joint name="head_2_joint" type="revolute">
    <parent link="head_1_link" />
    <child link="head_2_link" />
    <origin rpy="1.57079632679 0 0" xyz="0.005 0.0 0.098" />
    <axis xyz="0 0 1" />
    <limit effort="2.77" lower="-1.0471975512" upper="0.785398163397" velocity="3.0" />
    <dynamics damping="0.5" friction="1.0" />
    <safety_controller k_position="20" k_velocity="20" soft_lower_limit="-0.977197551197" soft_upper_limit="0.785398163397" />
  </joint>
  <link name="xtion_link">
    <inertial>
      <origin rpy="0 0 0" xyz="-0.00936000000 -0.00003000000 -0.00273000000" />
      <mass value="0.21970000000" />
      <inertia ixx="0.00000429247" ixy="0.00000000000" ixz="0.00000002565" iyy="0.00000008027" iyz="0.00000000000" izz="0.00000427339" />
    </inertial>
  </link>
  <joint name="xtion_joint" type="fixed">
    <origin rpy="-1.57079632679 0.0 0.0" xyz="0.0908 0.08 0.0" />
    <parent link="head_2_link" />
    <child link="xtion_link" />
  </joint>
  <link name="xtion_optical_frame">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <mass value="0.001" />
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001" />
    </inertial>
  </link>
  <joint name="xtion_optical_joint" type="fixed">
    <origin rpy="-1.57079632679 0.0 -1.57079632679" xyz="0 0 0" />
    <parent link="xtion_link" />
    <child link="xtion_optical_frame" />
  </joint>
  <link name="xtion_depth_frame">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <mass value="0.001" />
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001" />
    </inertial>
  </link>
  <joint name="xtion_depth_joint" type="fixed">
    <origin rpy="0 0 0" xyz="0.0 0.047 0.0" />
    <parent link="xtion_link" />
    <child link="xtion_depth_frame" />
  </joint>
  <link name="xtion_depth_optical_frame">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <mass value="0.001" />
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001" />
    </inertial>
  </link>
  <joint name="xtion_depth_optical_joint" type="fixed">
    <origin rpy="-1.57079632679 0.0 -1.57079632679" xyz="0 0 0" />
    <parent link="xtion_depth_frame" />
    <child link="xtion_depth_optical_frame" />
  </joint>
  <link name="xtion_rgb_frame">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <mass value="0.001" />
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001" />
    </inertial>
  </link>
  <joint name="xtion_rgb_joint" type="fixed">
    <origin rpy="0 0 0" xyz="0.0 0.022 0.0" />
    <parent link="xtion_link" />
    <child link="xtion_rgb_frame" />
  </joint>
  <link name="xtion_rgb_optical_frame">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <mass value="0.001" />
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001" />
    </inertial>
  </link>
  <joint name="xtion_rgb_optical_joint" type="fixed">
    <origin rpy="-1.57079632679 0.0 -1.57079632679" xyz="0 0 0" />
    <parent link="xtion_rgb_frame" />
    <child link="xtion_rgb_optical_frame" />
  </joint>
</robot>