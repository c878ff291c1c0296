<?xml version="1.0"?>
<!--
  A Panda-type 7-DoF arm (adapted from robot-urdf/tests/data/panda_like.urdf).
  The kinematic layout (offsets along the links, alternating +-pi/2 twists,
  all axes along local Z) and the joint limits follow the published geometry
  and datasheet of a Franka Emika Panda; the inertial parameters are
  invented, of realistic size (with off-diagonal products of inertia). A
  flange (link8) and a hand are attached by fixed joints, so they are merged
  into the body of joint 7; a payload goes on link "hand".
-->
<robot name="arm7">
  <link name="link0">
    <inertial>
      <origin xyz="-0.04 0 0.06" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.012" iyz="0" izz="0.012"/>
    </inertial>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="link0"/>
    <child link="link1"/>
    <origin xyz="0 0 0.333" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.175" effort="87"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0 -0.035 -0.12" rpy="0 0 0"/>
      <mass value="3.5"/>
      <inertia ixx="0.025" ixy="0" ixz="0" iyy="0.024" iyz="0.002" izz="0.006"/>
    </inertial>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7628" upper="1.7628" velocity="2.175" effort="87"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0 -0.12 0.035" rpy="0 0 0"/>
      <mass value="3.5"/>
      <inertia ixx="0.025" ixy="0" ixz="0" iyy="0.006" iyz="-0.002" izz="0.024"/>
    </inertial>
  </link>

  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 -0.316 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.175" effort="87"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.04 0.03 -0.07" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.013" ixy="0" ixz="0.001" iyy="0.012" iyz="0" izz="0.005"/>
    </inertial>
  </link>

  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0718" upper="-0.0698" velocity="2.175" effort="87"/>
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="-0.04 0.1 0.03" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.013" ixy="0.001" ixz="0" iyy="0.005" iyz="0" izz="0.012"/>
    </inertial>
  </link>

  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.61" effort="12"/>
  </joint>
  <link name="link5">
    <inertial>
      <origin xyz="0 0.04 -0.11" rpy="0 0 0"/>
      <mass value="2.6"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.018" iyz="0.0015" izz="0.004"/>
    </inertial>
  </link>

  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.0175" upper="3.7525" velocity="2.61" effort="12"/>
  </joint>
  <link name="link6">
    <inertial>
      <origin xyz="0.05 -0.01 0.01" rpy="0 0 0"/>
      <mass value="1.6"/>
      <inertia ixx="0.003" ixy="0.0003" ixz="0" iyy="0.004" iyz="0" izz="0.005"/>
    </inertial>
  </link>

  <joint name="joint7" type="revolute">
    <parent link="link6"/>
    <child link="link7"/>
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.61" effort="12"/>
  </joint>
  <link name="link7">
    <inertial>
      <origin xyz="0.01 0.005 0.08" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.0012" ixy="0" ixz="0" iyy="0.0011" iyz="0" izz="0.0008"/>
    </inertial>
  </link>

  <joint name="joint8" type="fixed">
    <parent link="link7"/>
    <child link="link8"/>
    <origin xyz="0 0 0.107" rpy="0 0 0"/>
  </joint>
  <link name="link8"/>

  <joint name="hand_joint" type="fixed">
    <parent link="link8"/>
    <child link="hand"/>
    <origin xyz="0 0 0" rpy="0 0 -0.7853981633974483"/>
  </joint>
  <link name="hand">
    <inertial>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <mass value="0.75"/>
      <inertia ixx="0.0025" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0025"/>
    </inertial>
  </link>
</robot>
