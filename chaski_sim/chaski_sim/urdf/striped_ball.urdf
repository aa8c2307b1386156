<?xml version="1.0"?>
<!-- A striped ball of an arm's private workspace: a white ball with two coloured bands
     (dark blue). Radius 0.03 m, 50 g. -->
<robot name="striped_ball">
  <link name="ball">
    <inertial><origin xyz="0 0 0"/><mass value="0.05"/><inertia ixx="1.8e-5" ixy="0" ixz="0" iyy="1.8e-5" iyz="0" izz="1.8e-5"/></inertial>
    <visual><geometry><sphere radius="0.03"/></geometry><material name="white"><color rgba="0.96 0.96 0.94 1"/></material></visual>
    <visual><origin xyz="0 0 0.011"/><geometry><cylinder radius="0.0292" length="0.008"/></geometry><material name="band"><color rgba="0.08 0.10 0.35 1"/></material></visual>
    <visual><origin xyz="0 0 -0.011"/><geometry><cylinder radius="0.0292" length="0.008"/></geometry><material name="band"/></visual>
    <visual><origin xyz="0 0.011 0" rpy="1.5708 0 0"/><geometry><cylinder radius="0.0292" length="0.008"/></geometry><material name="band"/></visual>
    <visual><origin xyz="0 -0.011 0" rpy="1.5708 0 0"/><geometry><cylinder radius="0.0292" length="0.008"/></geometry><material name="band"/></visual>
    <collision><geometry><sphere radius="0.03"/></geometry></collision>
  </link>
</robot>
