<?xml version="1.0"?>
<!-- The paper's 4-DOF planar arm (Section 6): four revolute joints about z, links along x at q = 0.
     Choices (the paper gives none): 0.4 m links (reach 1.6 m); masses 3.0/2.5/1.5/1.0 kg as uniform rods
     (Izz = m L^2 / 12 about the centre); efforts 150/100/60/30 N m and speeds 6/6/8/8 rad/s, chosen so that
     the 2.5 m/s end-effector task is feasible and the servo saturates in the contact-admittance sweep;
     positions +-2.9 rad. Geometry: a 4 cm radius cylinder per link (the simulation treats it as a capsule). -->
<robot name="planar4">
  <material name="grey"><color rgba="0.5 0.5 0.5 1"/></material>
  <link name="base_link">
    <visual><geometry><cylinder radius="0.06" length="0.05"/></geometry><material name="grey"/></visual>
  </link>
  <link name="link1">
    <inertial><origin xyz="0.2000 0 0"/><mass value="3.0"/>
      <inertia ixx="0.0024" ixy="0" ixz="0" iyy="0.04" iyz="0" izz="0.04"/></inertial>
    <visual><origin xyz="0.2000 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.04" length="0.4"/></geometry><material name="link1_color"><color rgba="0.85 0.45 0.1 1"/></material></visual>
    <collision><origin xyz="0.2000 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.04" length="0.4"/></geometry></collision>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/><child link="link1"/>
    <origin xyz="0.0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="150.0" velocity="6.0"/>
  </joint>
  <link name="link2">
    <inertial><origin xyz="0.2000 0 0"/><mass value="2.5"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.0333333" iyz="0" izz="0.0333333"/></inertial>
    <visual><origin xyz="0.2000 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.04" length="0.4"/></geometry><material name="link2_color"><color rgba="0.2 0.5 0.85 1"/></material></visual>
    <collision><origin xyz="0.2000 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.04" length="0.4"/></geometry></collision>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="100.0" velocity="6.0"/>
  </joint>
  <link name="link3">
    <inertial><origin xyz="0.2000 0 0"/><mass value="1.5"/>
      <inertia ixx="0.0012" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
    <visual><origin xyz="0.2000 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.04" length="0.4"/></geometry><material name="link3_color"><color rgba="0.3 0.7 0.3 1"/></material></visual>
    <collision><origin xyz="0.2000 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.04" length="0.4"/></geometry></collision>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="60.0" velocity="8.0"/>
  </joint>
  <link name="link4">
    <inertial><origin xyz="0.2000 0 0"/><mass value="1.0"/>
      <inertia ixx="0.0008" ixy="0" ixz="0" iyy="0.0133333" iyz="0" izz="0.0133333"/></inertial>
    <visual><origin xyz="0.2000 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.04" length="0.4"/></geometry><material name="link4_color"><color rgba="0.6 0.3 0.7 1"/></material></visual>
    <collision><origin xyz="0.2000 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.04" length="0.4"/></geometry></collision>
  </link>
  <joint name="joint4" type="revolute">
    <parent link="link3"/><child link="link4"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="30.0" velocity="8.0"/>
  </joint>
  <link name="ee"/>
  <joint name="ee_joint" type="fixed">
    <parent link="link4"/><child link="ee"/><origin xyz="0.4 0 0" rpy="0 0 0"/>
  </joint>
</robot>
