<?xml version="1.0"?>
<!--
  Two-link planar arm of thesis chapter 2 (section 2.2, Fig. 2.1, dynamic model eq. 2.27).
    M1 = M2 = 1 kg point masses at the link tips, L1 = L2 = 1 m, no link inertia.
  Convention: the thesis's plane (O, X, Y) with Y up is the URDF's (x, z) plane with z up; both joints
  turn about +y, so that at q = 0 the arm points straight up and
      x = L1 sin(q1) + L2 sin(q1 + q2),   z = L1 cos(q1) + L2 cos(q1 + q2)      (eq. 2.3, y_thesis = z)
  i.e. joint angles are measured from the vertical exactly as in the thesis. Gravity is -z (9.81 m/s²).
  Frame "ee" is the tip of link 2 (the end effector of eq. 2.3).
-->
<robot name="planar_2dof">
  <link name="base">
    <visual><origin xyz="0 0 -0.05"/><geometry><box size="0.2 0.2 0.1"/></geometry>
      <material name="grey"><color rgba="0.5 0.5 0.5 1"/></material></visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="100" velocity="20"/>
  </joint>
  <link name="link1">
    <inertial><origin xyz="0 0 1"/><mass value="1"/>
      <inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.5"/><geometry><cylinder radius="0.03" length="1"/></geometry>
      <material name="blue"><color rgba="0.2 0.4 0.8 1"/></material></visual>
    <visual><origin xyz="0 0 1"/><geometry><sphere radius="0.08"/></geometry>
      <material name="orange"><color rgba="0.9 0.5 0.1 1"/></material></visual>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 1"/><axis xyz="0 1 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="100" velocity="20"/>
  </joint>
  <link name="link2">
    <inertial><origin xyz="0 0 1"/><mass value="1"/>
      <inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.5"/><geometry><cylinder radius="0.03" length="1"/></geometry>
      <material name="blue"/></visual>
    <visual><origin xyz="0 0 1"/><geometry><sphere radius="0.08"/></geometry>
      <material name="orange"/></visual>
  </link>
  <joint name="ee_joint" type="fixed">
    <parent link="link2"/><child link="ee"/><origin xyz="0 0 1"/>
  </joint>
  <link name="ee"/>
</robot>
