<?xml version="1.0"?>
<!-- A 3-link human arm (shoulder, elbow, wrist) in a vertical plane: 0.3048 + 0.3048 + 0.1504 m =
     0.76 m, the reach the paper's points need (docs/METHOD.md section 7). Masses: the same uniform
     rods as the paper's 2-link arm, 0.175 kg per 0.3048 m (0.574 kg/m), so the hand is
     0.175 * 0.1504 / 0.3048 = 0.08635 kg. Inertia about each rod's centre m L^2 / 12 about the
     joint axis (thin rod). Effort limits: the paper's 45 and 20 N m for shoulder and elbow; the
     wrist's 10 N m is our choice (the paper names none). Frame convention as planar_2r.urdf. -->
<robot name="planar_3r_human_arm">
  <material name="base_grey"><color rgba="0.35 0.35 0.38 1"/></material>
  <material name="link1_colour"><color rgba="0.90 0.45 0.10 1"/></material>
  <material name="link2_colour"><color rgba="0.15 0.45 0.85 1"/></material>
  <material name="link3_colour"><color rgba="0.20 0.70 0.30 1"/></material>
  <link name="base_link">
    <visual>
      <origin xyz="0 0 -0.03" rpy="0 0 0"/>
      <geometry><box size="0.06 0.06 0.06"/></geometry>
      <material name="base_grey"/>
    </visual>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="45" velocity="10"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.1524 0 0" rpy="0 0 0"/>
      <mass value="0.175"/>
      <inertia ixx="1.3671875e-05" ixy="0" ixz="0" iyy="0.001354836" iyz="0" izz="0.001354836"/>
    </inertial>
    <visual>
      <origin xyz="0.1524 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.0125" length="0.3048"/></geometry>
      <material name="link1_colour"/>
    </visual>
    <collision>
      <origin xyz="0.1524 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.0125" length="0.3048"/></geometry>
    </collision>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.3048 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="20" velocity="10"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.1524 0 0" rpy="0 0 0"/>
      <mass value="0.175"/>
      <inertia ixx="1.3671875e-05" ixy="0" ixz="0" iyy="0.001354836" iyz="0" izz="0.001354836"/>
    </inertial>
    <visual>
      <origin xyz="0.1524 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.0125" length="0.3048"/></geometry>
      <material name="link2_colour"/>
    </visual>
    <collision>
      <origin xyz="0.1524 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.0125" length="0.3048"/></geometry>
    </collision>
  </link>
  <joint name="wrist" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.3048 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="10" velocity="10"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.0752 0 0" rpy="0 0 0"/>
      <mass value="0.08635170604"/>
      <inertia ixx="6.746227034e-06" ixy="0" ixz="0" iyy="0.000162774117235" iyz="0" izz="0.000162774117235"/>
    </inertial>
    <visual>
      <origin xyz="0.0752 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.0125" length="0.1504"/></geometry>
      <material name="link3_colour"/>
    </visual>
    <collision>
      <origin xyz="0.0752 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.0125" length="0.1504"/></geometry>
    </collision>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="link3"/>
    <child link="tip"/>
    <origin xyz="0.1504 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
