<?xml version="1.0"?>
<!-- A 7-DOF arm shaped after the Barrett WAM, built from primitives and the WAM's public dimensions:
     shoulder height 0.346 m, upper arm 0.55 m with a 0.045 m elbow offset, forearm 0.3 m, wrist 0.06 m,
     and the WAM's joint limits. The hand is a palm with three fingers (BarrettHand-like, rigid); the
     fixed "tool" link marks the grasp point, the centre of a held 0.03 m ball.
     Zero pose: the arm points straight up. Masses are the WAM's published link masses, rounded. -->
<robot name="wam7">
  <material name="pedestal"><color rgba="0.25 0.25 0.28 1"/></material>
  <material name="shell"><color rgba="0.82 0.84 0.86 1"/></material>
  <material name="joint"><color rgba="0.35 0.36 0.40 1"/></material>
  <material name="hand"><color rgba="0.20 0.20 0.22 1"/></material>

  <link name="base_link">
    <inertial><origin xyz="0 0 0.17"/><mass value="10"/><inertia ixx="0.12" ixy="0" ixz="0" iyy="0.12" iyz="0" izz="0.04"/></inertial>
    <visual><origin xyz="0 0 0.15"/><geometry><cylinder radius="0.09" length="0.30"/></geometry><material name="pedestal"/></visual>
    <visual><origin xyz="0 0 0.01"/><geometry><box size="0.26 0.26 0.02"/></geometry><material name="pedestal"/></visual>
    <collision><origin xyz="0 0 0.15"/><geometry><cylinder radius="0.09" length="0.30"/></geometry></collision>
  </link>

  <joint name="j1" type="revolute">
    <parent link="base_link"/><child link="shoulder_yaw"/>
    <origin xyz="0 0 0.346"/><axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="200" velocity="2.0"/>
  </joint>
  <link name="shoulder_yaw">
    <inertial><origin xyz="0 0 0"/><mass value="10.8"/><inertia ixx="0.05" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.05"/></inertial>
    <visual><origin xyz="0 0 -0.03"/><geometry><cylinder radius="0.085" length="0.09"/></geometry><material name="shell"/></visual>
    <collision><origin xyz="0 0 -0.03"/><geometry><cylinder radius="0.085" length="0.09"/></geometry></collision>
  </link>

  <joint name="j2" type="revolute">
    <parent link="shoulder_yaw"/><child link="shoulder_pitch"/>
    <origin xyz="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="200" velocity="2.0"/>
  </joint>
  <link name="shoulder_pitch">
    <inertial><origin xyz="0 0 0"/><mass value="3.9"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
    <visual><origin xyz="0 0 0" rpy="1.5708 0 0"/><geometry><cylinder radius="0.07" length="0.17"/></geometry><material name="joint"/></visual>
    <collision><origin xyz="0 0 0" rpy="1.5708 0 0"/><geometry><cylinder radius="0.07" length="0.17"/></geometry></collision>
  </link>

  <joint name="j3" type="revolute">
    <parent link="shoulder_pitch"/><child link="upper_arm"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" effort="100" velocity="2.0"/>
  </joint>
  <link name="upper_arm">
    <inertial><origin xyz="0 0 0.3"/><mass value="1.8"/><inertia ixx="0.05" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.003"/></inertial>
    <visual><origin xyz="0 0 0.29"/><geometry><cylinder radius="0.045" length="0.48"/></geometry><material name="shell"/></visual>
    <visual><origin xyz="0.0225 0 0.55"/><geometry><box size="0.12 0.09 0.09"/></geometry><material name="shell"/></visual>
    <collision><origin xyz="0 0 0.29"/><geometry><cylinder radius="0.045" length="0.48"/></geometry></collision>
  </link>

  <joint name="j4" type="revolute">
    <parent link="upper_arm"/><child link="forearm"/>
    <origin xyz="0.045 0 0.55"/><axis xyz="0 1 0"/>
    <limit lower="-0.9" upper="3.1" effort="100" velocity="2.0"/>
  </joint>
  <link name="forearm">
    <inertial><origin xyz="-0.045 0 0.14"/><mass value="2.4"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.002"/></inertial>
    <visual><origin xyz="0 0 0" rpy="1.5708 0 0"/><geometry><cylinder radius="0.05" length="0.11"/></geometry><material name="joint"/></visual>
    <visual><origin xyz="-0.045 0 0.16"/><geometry><cylinder radius="0.038" length="0.26"/></geometry><material name="shell"/></visual>
    <collision><origin xyz="-0.045 0 0.16"/><geometry><cylinder radius="0.038" length="0.26"/></geometry></collision>
  </link>

  <joint name="j5" type="revolute">
    <parent link="forearm"/><child link="wrist_yaw"/>
    <origin xyz="-0.045 0 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-4.76" upper="1.24" effort="30" velocity="3.0"/>
  </joint>
  <link name="wrist_yaw">
    <inertial><origin xyz="0 0 0"/><mass value="0.12"/><inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0002"/></inertial>
    <visual><origin xyz="0 0 -0.01"/><geometry><cylinder radius="0.042" length="0.04"/></geometry><material name="joint"/></visual>
    <collision><origin xyz="0 0 -0.01"/><geometry><cylinder radius="0.042" length="0.04"/></geometry></collision>
  </link>

  <joint name="j6" type="revolute">
    <parent link="wrist_yaw"/><child link="wrist_pitch"/>
    <origin xyz="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.6" upper="1.6" effort="30" velocity="3.0"/>
  </joint>
  <link name="wrist_pitch">
    <inertial><origin xyz="0 0 0.02"/><mass value="0.42"/><inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0005"/></inertial>
    <visual><origin xyz="0 0 0.02"/><geometry><sphere radius="0.04"/></geometry><material name="shell"/></visual>
    <collision><origin xyz="0 0 0.02"/><geometry><sphere radius="0.04"/></geometry></collision>
  </link>

  <joint name="j7" type="revolute">
    <parent link="wrist_pitch"/><child link="hand"/>
    <origin xyz="0 0 0.06"/><axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="10" velocity="3.0"/>
  </joint>
  <link name="hand">
    <inertial><origin xyz="0 0 0.04"/><mass value="1.2"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial>
    <visual><origin xyz="0 0 0.035"/><geometry><cylinder radius="0.045" length="0.07"/></geometry><material name="hand"/></visual>
    <visual><origin xyz="0.042 0 0.11"/><geometry><box size="0.012 0.022 0.08"/></geometry><material name="hand"/></visual>
    <visual><origin xyz="-0.021 0.0364 0.11"/><geometry><box size="0.012 0.022 0.08"/></geometry><material name="hand"/></visual>
    <visual><origin xyz="-0.021 -0.0364 0.11"/><geometry><box size="0.012 0.022 0.08"/></geometry><material name="hand"/></visual>
    <collision><origin xyz="0 0 0.035"/><geometry><cylinder radius="0.045" length="0.07"/></geometry></collision>
  </link>

  <joint name="tool_joint" type="fixed">
    <parent link="hand"/><child link="tool"/>
    <origin xyz="0 0 0.11"/>
  </joint>
  <link name="tool">
    <inertial><origin xyz="0 0 0"/><mass value="0.001"/><inertia ixx="1e-7" ixy="0" ixz="0" iyy="1e-7" iyz="0" izz="1e-7"/></inertial>
  </link>
</robot>
