<?xml version="1.0"?>
<!--
  A 6-DoF industrial-style arm (shoulder pan/lift, elbow, three wrist joints)
  of about 0.85 m reach and 5 kg payload class, with a tool flange and a small
  gripper fixed to the last link. Invented but realistic numbers: links are
  modelled as tubes (rod inertias) and the masses include the drives.
  At q = 0 the upper arm and forearm point up along Z0.
-->
<robot name="arm6">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="1.0e-2" ixy="0" ixz="0" iyy="1.0e-2" iyz="0" izz="1.2e-2"/>
    </inertial>
  </link>

  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0.089" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.14" effort="150.0"/>
  </joint>

  <link name="shoulder_link">
    <inertial>
      <origin xyz="0 0.01 0" rpy="0 0 0"/>
      <mass value="3.7"/>
      <inertia ixx="1.03e-2" ixy="0" ixz="0" iyy="1.03e-2" iyz="0" izz="6.66e-3"/>
    </inertial>
  </link>

  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0.136 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.14" effort="150.0"/>
  </joint>

  <link name="upper_arm_link">
    <inertial>
      <origin xyz="0 0 0.2125" rpy="0 0 0"/>
      <mass value="6.0"/>
      <inertia ixx="9.36e-2" ixy="0" ixz="0" iyy="9.36e-2" iyz="0" izz="1.08e-2"/>
    </inertial>
  </link>

  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="0 -0.12 0.425" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="3.14" effort="150.0"/>
  </joint>

  <link name="forearm_link">
    <inertial>
      <origin xyz="0 0 0.196" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="3.9544e-2" ixy="0" ixz="0" iyy="3.9544e-2" iyz="0" izz="3.0375e-3"/>
    </inertial>
  </link>

  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="0 0 0.392" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.14" effort="28.0"/>
  </joint>

  <link name="wrist_1_link">
    <inertial>
      <!-- a tube along the local Y axis, described in a rotated inertial frame -->
      <origin xyz="0 0.09 0" rpy="1.5707963267948966 0 0"/>
      <mass value="0.9"/>
      <inertia ixx="1.11e-3" ixy="0" ixz="0" iyy="1.11e-3" iyz="0" izz="7.2e-4"/>
    </inertial>
  </link>

  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 0.093 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.14" effort="28.0"/>
  </joint>

  <link name="wrist_2_link">
    <inertial>
      <origin xyz="0 0 0.09" rpy="0 0 0"/>
      <mass value="0.9"/>
      <inertia ixx="1.11e-3" ixy="0" ixz="0" iyy="1.11e-3" iyz="0" izz="7.2e-4"/>
    </inertial>
  </link>

  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0 0.095" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.14" effort="28.0"/>
  </joint>

  <link name="wrist_3_link">
    <inertial>
      <origin xyz="0 0.06 0" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="1.099e-4" ixy="0" ixz="0" iyy="1.5313e-4" iyz="0" izz="1.099e-4"/>
    </inertial>
  </link>

  <joint name="flange_joint" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="tool0"/>
    <origin xyz="0 0.082 0" rpy="-1.5707963267948966 0 0"/>
  </joint>

  <link name="tool0"/>

  <joint name="gripper_joint" type="fixed">
    <parent link="tool0"/>
    <child link="gripper"/>
    <origin xyz="0 0 0.01" rpy="0 0 0.7853981633974483"/>
  </joint>

  <link name="gripper">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="8.0e-4" ixy="0" ixz="0" iyy="6.0e-4" iyz="0" izz="5.0e-4"/>
    </inertial>
  </link>
</robot>
