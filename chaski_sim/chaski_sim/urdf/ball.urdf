<?xml version="1.0"?>
<!-- A plain ball of the shared workspace: radius 0.03 m, 50 g. -->
<robot name="ball">
  <link name="ball">
    <inertial><origin xyz="0 0 0"/><mass value="0.05"/><inertia ixx="1.8e-5" ixy="0" ixz="0" iyy="1.8e-5" iyz="0" izz="1.8e-5"/></inertial>
    <visual><geometry><sphere radius="0.03"/></geometry><material name="red"><color rgba="0.85 0.12 0.10 1"/></material></visual>
    <collision><geometry><sphere radius="0.03"/></geometry></collision>
  </link>
</robot>
