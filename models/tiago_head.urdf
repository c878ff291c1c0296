<?xml version="1.0"?>
<!--
  TIAGo head (2-DoF pan-tilt), written from the paper's Table 1, Fig. 2 and
  Appendix A. No meshes: only the kinematics and inertias the dynamics need.

  Frames (zero pose, Appendix A): frame {0} = torso_lift_link at the top of the
  torso, pan axis = Z0. Frame {1} = head_1_link turns about Z0 (head_1_joint).
  Frame {2} = head_2_link sits L = 0.098 m along Z1 and is rotated by +pi/2
  about X1, so that X2 and X1 are aligned with X0 and Y2 with Z0 (= Z1); the
  tilt joint head_2_joint turns about Z2, which at q = 0 points along -Y0.

  Inertial data (Table 1): m1 = 0.622 kg with CoG1 0.072 m along Z1,
  I1 = diag(1.192, 1.402, 0.889) 1e-3 kg m^2; m2 = 0.661 kg with CoG2 at
  (D2x, D2y) = (0.047, 0.055) m in frame {2}, I2 = diag(4.620, 4.861, 3.132)
  1e-3 kg m^2; inertias about the CoG in the axes of the link frame.
  Limits (Table 2): q1 in [-75, 75] deg, q2 in [-60, 45] deg, |qd| <= 3 rad/s,
  |tau| <= 6 N m.
-->
<robot name="tiago_head">
  <link name="torso_lift_link"/>

  <joint name="head_1_joint" type="revolute">
    <parent link="torso_lift_link"/>
    <child link="head_1_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.3089969389957472" upper="1.3089969389957472" velocity="3.0" effort="6.0"/>
  </joint>

  <link name="head_1_link">
    <inertial>
      <origin xyz="0 0 0.072" rpy="0 0 0"/>
      <mass value="0.622"/>
      <inertia ixx="1.192e-3" ixy="0" ixz="0" iyy="1.402e-3" iyz="0" izz="0.889e-3"/>
    </inertial>
  </link>

  <joint name="head_2_joint" type="revolute">
    <parent link="head_1_link"/>
    <child link="head_2_link"/>
    <origin xyz="0 0 0.098" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.0471975511965976" upper="0.7853981633974483" velocity="3.0" effort="6.0"/>
  </joint>

  <link name="head_2_link">
    <inertial>
      <origin xyz="0.047 0.055 0" rpy="0 0 0"/>
      <mass value="0.661"/>
      <inertia ixx="4.620e-3" ixy="0" ixz="0" iyy="4.861e-3" iyz="0" izz="3.132e-3"/>
    </inertial>
  </link>
</robot>
