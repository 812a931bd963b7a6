<?xml version="1.0"?>
<!--
  Mobile manipulator of thesis chapter 4: the differential-drive base of ddmr.urdf with the 6-DOF arm of
  arm_6dof.urdf mounted at the axle midpoint A, 0.25 m above the ground.
  The mount height is not stated in the thesis; 0.25 m is the value its own chapter 4 numbers imply: with
  the desired posture of section 4.6 (q2 = 0, q3 = 1.5669) the wrist is at height z_M + l1 + l3 sin(q3)
  = z_M + 1.5 and must reach N_z = 1.75 m, so z_M = 0.25 m (and its horizontal reach l2 + l3 cos q3 = 1.004 m
  matches R = (L2 + L3)/2 = 1 m). 0.25 m is also the top of the chassis box.

  Differential-drive base of thesis chapter 3 (Fig. 3.2, constraints eq. 3.3-3.8, model eq. 3.15-3.20):
    m_c = 1 kg, I_c = 1 kg m² (platform without wheels, about its centre of mass C),
    m_w = 0.1 kg, I_w = 0.1 kg m² (each wheel + rotor, about its axle), I_m = 0.1 kg m² (about a diameter).
  The thesis never gives the wheel radius R, the half-track L, nor the offset d from the axle midpoint A to
  C. Chosen here (a small indoor base): R = 0.15 m, L = 0.3 m, d = 0.1 m.
  The base frame "base_link" is at A on the ground, x forward. Load it with root_joint="planar": then
  q = [x_a, y_a, theta, q1..q6, cos/sin phi_L, cos/sin phi_R]  (Pinocchio orders sibling joints by name).
  The right wheel is at y = -L, so that its rim speed is
  v + L thetadot (eq. 3.6); both wheels turn about +y, so a positive wheel angle rolls forward.
  The passive caster is drawn but has no mass (the thesis ignores it); the planar root carries the weight.

  6-DOF arm of thesis chapter 4 (Fig. 4.1, forward model eq. 4.1, parameters section 4.7):
    m = [m1, m2, m3] = [2, 0.5, 0.3] kg, L = [l1, l2, l3] = [0.5, 1, 1] m, wrist inertias I4 = I5 = I6 = 0.1.
  Joint 1 turns about z at the foot of a column of height l1; joints 2, 3 about -y at its top, so that
      x = (l2 c2 + l3 c23) c1,  y = (l2 c2 + l3 c23) s1,  z = l1 + l2 s2 + l3 s23           (eq. 4.1)
  m1 sits on the axis at height l1 (potential energy eq. 4.4). The thesis's kinetic energy (eq. 4.3) also
  has a term m1 l1² w1²/2, i.e. an inertia m1 l1² = 0.5 kg m² about the column axis: the column link gets
  izz = 0.5 so that d11 of the thesis is reproduced (see docs/errata.md). m2, m3 are point masses at the
  tips of links 2 and 3. The wrist (joints 4 roll, 5 pitch, 6 roll) sits at the tip of link 3; each wrist
  body is massless with inertia 0.1 kg m² about its own joint axis only, which is the diagonal
  diag(I4, I5, I6) of the thesis's M (section 4.3.3) when the wrist is at rest. Frame "ee" is the wrist
  centre, the point of eq. 4.1.
-->
<robot name="mmr_6dof">
  <link name="base_link"/>
  <joint name="chassis_joint" type="fixed">
    <parent link="base_link"/><child link="chassis"/><origin xyz="0 0 0"/>
  </joint>
  <link name="chassis">
    <inertial><origin xyz="0.1 0 0.175"/><mass value="1"/>
      <inertia ixx="0.05" iyy="0.05" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.1 0 0.175"/><geometry><box size="0.7 0.5 0.15"/></geometry>
      <material name="body"><color rgba="0.85 0.85 0.8 1"/></material></visual>
    <visual><origin xyz="0.38 0 0.05"/><geometry><sphere radius="0.05"/></geometry>
      <material name="black"><color rgba="0.1 0.1 0.1 1"/></material></visual>
    <visual><origin xyz="0.42 0 0.175"/><geometry><box size="0.06 0.2 0.05"/></geometry>
      <material name="red"><color rgba="0.8 0.1 0.1 1"/></material></visual>
  </link>
  <joint name="wheel_right_joint" type="continuous">
    <parent link="chassis"/><child link="wheel_right"/>
    <origin xyz="0 -0.3 0.15"/><axis xyz="0 1 0"/>
    <limit effort="150" velocity="50"/>
  </joint>
  <link name="wheel_right">
    <inertial><origin xyz="0 0 0"/><mass value="0.1"/>
      <inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0" rpy="1.5708 0 0"/><geometry><cylinder radius="0.15" length="0.05"/></geometry>
      <material name="black"/></visual>
    <visual><origin xyz="0 -0.03 0.07"/><geometry><box size="0.03 0.01 0.14"/></geometry>
      <material name="grey"><color rgba="0.6 0.6 0.6 1"/></material></visual>
  </link>
  <joint name="wheel_left_joint" type="continuous">
    <parent link="chassis"/><child link="wheel_left"/>
    <origin xyz="0 0.3 0.15"/><axis xyz="0 1 0"/>
    <limit effort="150" velocity="50"/>
  </joint>
  <link name="wheel_left">
    <inertial><origin xyz="0 0 0"/><mass value="0.1"/>
      <inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0" rpy="1.5708 0 0"/><geometry><cylinder radius="0.15" length="0.05"/></geometry>
      <material name="black"/></visual>
    <visual><origin xyz="0 0.03 0.07"/><geometry><box size="0.03 0.01 0.14"/></geometry>
      <material name="grey"/></visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="chassis"/><child link="column"/>
    <origin xyz="0 0 0.25"/><axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="100" velocity="10"/>
  </joint>
  <link name="column">
    <inertial><origin xyz="0 0 0.5"/><mass value="2"/>
      <inertia ixx="0" iyy="0" izz="0.5" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.25"/><geometry><cylinder radius="0.06" length="0.5"/></geometry>
      <material name="grey"><color rgba="0.55 0.55 0.6 1"/></material></visual>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="column"/><child link="link2"/>
    <origin xyz="0 0 0.5"/><axis xyz="0 -1 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="100" velocity="10"/>
  </joint>
  <link name="link2">
    <inertial><origin xyz="1 0 0"/><mass value="0.5"/>
      <inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><sphere radius="0.07"/></geometry>
      <material name="dark"><color rgba="0.2 0.2 0.2 1"/></material></visual>
    <visual><origin xyz="0.5 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.04" length="1"/></geometry>
      <material name="blue"><color rgba="0.2 0.4 0.8 1"/></material></visual>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="1 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="100" velocity="10"/>
  </joint>
  <link name="link3">
    <inertial><origin xyz="1 0 0"/><mass value="0.3"/>
      <inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><sphere radius="0.06"/></geometry>
      <material name="dark"/></visual>
    <visual><origin xyz="0.5 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.035" length="1"/></geometry>
      <material name="orange"><color rgba="0.9 0.5 0.1 1"/></material></visual>
  </link>
  <joint name="joint4" type="revolute">
    <parent link="link3"/><child link="wrist4"/>
    <origin xyz="1 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="100" velocity="10"/>
  </joint>
  <link name="wrist4">
    <inertial><origin xyz="0 0 0"/><mass value="0"/>
      <inertia ixx="0.1" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><sphere radius="0.06"/></geometry>
      <material name="dark"/></visual>
  </link>
  <joint name="joint5" type="revolute">
    <parent link="wrist4"/><child link="wrist5"/>
    <origin xyz="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="100" velocity="10"/>
  </joint>
  <link name="wrist5">
    <inertial><origin xyz="0 0 0"/><mass value="0"/>
      <inertia ixx="0" iyy="0.1" izz="0" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.06 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.03" length="0.12"/></geometry>
      <material name="grey"/></visual>
  </link>
  <joint name="joint6" type="revolute">
    <parent link="wrist5"/><child link="wrist6"/>
    <origin xyz="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="100" velocity="10"/>
  </joint>
  <link name="wrist6">
    <inertial><origin xyz="0 0 0"/><mass value="0"/>
      <inertia ixx="0.1" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.14 0 0"/><geometry><box size="0.04 0.12 0.02"/></geometry>
      <material name="green"><color rgba="0.2 0.7 0.3 1"/></material></visual>
  </link>
  <joint name="ee_joint" type="fixed">
    <parent link="wrist6"/><child link="ee"/><origin xyz="0 0 0"/>
  </joint>
  <link name="ee"/>
</robot>
