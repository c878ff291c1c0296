<?xml version="1.0"?>
<!--
  A test fixture for `lpvkit init` (tests/cli_init.rs): a 4-DoF arm whose
  URDF gives no usable limits for most joints. joint1 is continuous with no
  <limit> at all; joint2 is revolute over +-2*pi with velocity and effort 0
  (urdf-rs requires both attributes; robot-urdf reads 0 as "no limit");
  joint3 has position and velocity limits but effort 0; joint4 is
  continuous with only a velocity limit.
  Geometry and inertias as models/arm3.urdf plus a small wrist roll.
-->
<robot name="arm4_unlimited">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="4.0e-3" ixy="0" ixz="0" iyy="4.0e-3" iyz="0" izz="5.0e-3"/>
    </inertial>
  </link>

  <joint name="joint1" type="continuous">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="1.75e-3" ixy="0" ixz="0" iyy="1.75e-3" iyz="0" izz="1.5e-3"/>
    </inertial>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="0" effort="0"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="1.2e-3" ixy="0" ixz="0" iyy="1.185e-2" iyz="0" izz="1.185e-2"/>
    </inertial>
  </link>

  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6179938779914944" upper="2.6179938779914944" velocity="3.0" effort="0"/>
  </joint>

  <link name="link3">
    <inertial>
      <origin xyz="0.12 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="3.6e-4" ixy="0" ixz="0" iyy="4.3467e-3" iyz="0" izz="4.3467e-3"/>
    </inertial>
  </link>

  <joint name="joint4" type="continuous">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit velocity="4.0" effort="0"/>
  </joint>

  <link name="link4">
    <inertial>
      <origin xyz="0.02 0 0.01" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="4.0e-5" ixy="0" ixz="0" iyy="6.0e-5" iyz="0" izz="6.0e-5"/>
    </inertial>
  </link>
</robot>
