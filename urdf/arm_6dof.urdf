<?xml version="1.0"?>
<!--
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
  Gravity is -z. The arm stands on a fixed base at the world origin.
-->
<robot name="arm_6dof">
  <link name="base">
    <visual><origin xyz="0 0 0.02"/><geometry><cylinder radius="0.15" length="0.04"/></geometry>
      <material name="grey"><color rgba="0.55 0.55 0.6 1"/></material></visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/><child link="column"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="100" velocity="10"/>
  </joint>
  <link name="column">
    <inertial><origin xyz="0 0 0.5"/><mass value="2"/>
      <inertia ixx="0" iyy="0" izz="0.5" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.25"/><geometry><cylinder radius="0.06" length="0.5"/></geometry>
      <material name="grey"/></visual>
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
