<?xml version="1.0"?>
<!--
  Three-DOF arm of thesis section 2.5 (Fig. 2.19, DH Table 2.4, forward model eq. 2.54).
    M1 = M2 = 1 kg point masses at the tips of links 1 and 2, L1 = L2 = 1 m (section 2.6.4), no inertia.
  Joint 1 turns about the vertical z; joints 2 and 3 about the horizontal axis -y of the turned frame,
  so that (eq. 2.54)
      x = [L1 cos q2 + L2 cos(q2 + q3)] cos q1,  y = [...] sin q1,  z = L1 sin q2 + L2 sin(q2 + q3).
  Gravity is -z. Frame "ee" is the tip of link 2.
-->
<robot name="arm_3dof">
  <link name="base">
    <visual><origin xyz="0 0 -0.05"/><geometry><cylinder radius="0.15" length="0.1"/></geometry>
      <material name="grey"><color rgba="0.5 0.5 0.5 1"/></material></visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/><child link="link0"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="100" velocity="20"/>
  </joint>
  <link name="link0">
    <visual><origin xyz="0 0 0"/><geometry><sphere radius="0.07"/></geometry>
      <material name="dark"><color rgba="0.2 0.2 0.2 1"/></material></visual>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link0"/><child link="link1"/>
    <origin xyz="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="100" velocity="20"/>
  </joint>
  <link name="link1">
    <inertial><origin xyz="1 0 0"/><mass value="1"/>
      <inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.5 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.03" length="1"/></geometry>
      <material name="blue"><color rgba="0.2 0.4 0.8 1"/></material></visual>
    <visual><origin xyz="1 0 0"/><geometry><sphere radius="0.08"/></geometry>
      <material name="orange"><color rgba="0.9 0.5 0.1 1"/></material></visual>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="1 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="100" velocity="20"/>
  </joint>
  <link name="link2">
    <inertial><origin xyz="1 0 0"/><mass value="1"/>
      <inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.5 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.03" length="1"/></geometry>
      <material name="blue"/></visual>
    <visual><origin xyz="1 0 0"/><geometry><sphere radius="0.08"/></geometry>
      <material name="orange"/></visual>
  </link>
  <joint name="ee_joint" type="fixed">
    <parent link="link2"/><child link="ee"/><origin xyz="1 0 0"/>
  </joint>
  <link name="ee"/>
</robot>
