<?xml version="1.0"?>
<!--
  A 3-DoF arm (yaw, shoulder pitch, elbow pitch) of table-top size, with a tool
  fixed to the forearm. Invented but realistic numbers: links modelled as
  aluminium tubes (rod inertias), masses include the motors.
  At q = 0 the arm is stretched horizontally along X0; gravity acts along -Z0.
-->
<robot name="arm3">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="4.0e-3" ixy="0" ixz="0" iyy="4.0e-3" iyz="0" izz="5.0e-3"/>
    </inertial>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" velocity="3.0" effort="20.0"/>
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
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" velocity="3.0" effort="40.0"/>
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
    <limit lower="-2.6179938779914944" upper="2.6179938779914944" velocity="3.0" effort="15.0"/>
  </joint>

  <link name="link3">
    <inertial>
      <origin xyz="0.12 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="3.6e-4" ixy="0" ixz="0" iyy="4.3467e-3" iyz="0" izz="4.3467e-3"/>
    </inertial>
  </link>

  <joint name="tool_joint" type="fixed">
    <parent link="link3"/>
    <child link="tool"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
  </joint>

  <link name="tool">
    <inertial>
      <origin xyz="0.02 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="4.0e-5" ixy="0" ixz="0" iyy="6.0e-5" iyz="0" izz="6.0e-5"/>
    </inertial>
  </link>
</robot>
