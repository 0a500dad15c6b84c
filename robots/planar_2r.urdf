<?xml version="1.0"?>
<!-- The arm of the paper (docs/METHOD.md section 7 says where the paper contradicts itself): two
     uniform rods of 0.3048 m and 0.175 kg moving in a vertical plane. The first joint turns the
     world frame by +90 deg about X, so its axis (local z) is world -Y, and the plane's axes are
     x = world X, y = world Z (up): at q = 0 the arm points along +x, and gravity acts along -y.
     Each rod's inertia about its centre is m L^2 / 12 about the joint axis (thin rod); the 12.5 mm
     radius only sets the small moment about the rod's own axis and the drawn cylinder. Effort
     limits 45 and 20 N m are the paper's. -->
<robot name="planar_2r">
  <material name="base_grey"><color rgba="0.35 0.35 0.38 1"/></material>
  <material name="link1_colour"><color rgba="0.90 0.45 0.10 1"/></material>
  <material name="link2_colour"><color rgba="0.15 0.45 0.85 1"/></material>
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
  <joint name="tip_joint" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="0.3048 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
