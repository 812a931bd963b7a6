<?xml version="1.0"?>
<!--
  Differential-drive base of thesis chapter 3 (Fig. 3.2, constraints eq. 3.3-3.8, model eq. 3.15-3.20):
    m_c = 1 kg, I_c = 1 kg m² (platform without wheels, about its centre of mass C),
    m_w = 0.1 kg, I_w = 0.1 kg m² (each wheel + rotor, about its axle), I_m = 0.1 kg m² (about a diameter).
  The thesis never gives the wheel radius R, the half-track L, nor the offset d from the axle midpoint A to
  C. Chosen here (a small indoor base): R = 0.15 m, L = 0.3 m, d = 0.1 m.
  The base frame "base_link" is at A on the ground, x forward. Load it with root_joint="planar": then
  q = [x_a, y_a, theta, cos/sin phi_L, cos/sin phi_R] (eq. 3.9; continuous wheels take two entries each, and
  Pinocchio orders sibling joints by name, so the left wheel comes first). The right wheel is at y = -L, so that its rim speed is
  v + L thetadot (eq. 3.6); both wheels turn about +y, so a positive wheel angle rolls forward.
  The passive caster is drawn but has no mass (the thesis ignores it); the planar root carries the weight.
-->
<robot name="ddmr">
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
</robot>
