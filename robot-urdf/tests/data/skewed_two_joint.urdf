<?xml version="1.0"?>
<robot name="skewed"><link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0.12 -0.07 0.31" rpy="0.4 -0.9 1.3"/><axis xyz="0.3 -0.5 0.8"/>
    <limit lower="-3" upper="3" effort="5" velocity="2"/></joint>
  <link name="l1"><inertial><origin xyz="0.05 0.02 -0.04" rpy="0.2 0.1 -0.3"/><mass value="1.3"/>
    <inertia ixx="0.021" ixy="0.003" ixz="-0.004" iyy="0.018" iyz="0.002" izz="0.015"/></inertial></link>
  <joint name="f1" type="fixed"><parent link="l1"/><child link="m1"/>
    <origin xyz="0.0 0.09 0.05" rpy="-0.6 0.3 0.2"/></joint>
  <link name="m1"><inertial><origin xyz="0.01 -0.02 0.03" rpy="0 0 0"/><mass value="0.6"/>
    <inertia ixx="0.004" ixy="-0.001" ixz="0.0005" iyy="0.005" iyz="0.0008" izz="0.003"/></inertial></link>
  <joint name="j2" type="continuous"><parent link="m1"/><child link="l2"/>
    <origin xyz="-0.04 0.06 0.11" rpy="1.1 0.2 -0.7"/><axis xyz="-0.6 0.7 0.2"/></joint>
  <link name="l2"><inertial><origin xyz="0.07 0.01 0.02" rpy="-0.4 0.5 0.1"/><mass value="0.8"/>
    <inertia ixx="0.006" ixy="-0.0012" ixz="0.0009" iyy="0.007" iyz="0.0006" izz="0.005"/></inertial></link>
  <joint name="tool" type="fixed"><parent link="l2"/><child link="t"/>
    <origin xyz="0.1 0.0 -0.05" rpy="0.3 0.3 0.3"/></joint>
  <link name="t"><inertial><origin xyz="0.0 0.02 0.0" rpy="0 0 0"/><mass value="0.25"/>
    <inertia ixx="0.0004" ixy="0.0001" ixz="0" iyy="0.0005" iyz="-0.0001" izz="0.0003"/></inertial></link>
</robot>"
