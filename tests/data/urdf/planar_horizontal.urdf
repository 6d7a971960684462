<?xml version="1.0"?>
<!-- A three-link arm moving in a horizontal plane (joints about z) on a table-top base, with
     its links along x at zero, the second joint's frame yawed, and a tool frame at the tip. -->
<robot name="scara_like">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/>
    </inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base_link"/>
    <child link="upper"/>
    <origin xyz="0 0 0.1" rpy="0 0 0.4"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="40" velocity="3"/>
  </joint>
  <link name="upper">
    <inertial>
      <origin xyz="0.16 0 0" rpy="0 0 0"/>
      <mass value="1.7"/>
      <inertia ixx="0.0012" ixy="0" ixz="0" iyy="0.0151" iyz="0" izz="0.0153"/>
    </inertial>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="upper"/>
    <child link="fore"/>
    <origin xyz="0.35 0 0" rpy="0 0 -0.25"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="20" velocity="3"/>
  </joint>
  <link name="fore">
    <inertial>
      <origin xyz="0.12 0 0" rpy="0 0 0"/>
      <mass value="0.9"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0062" iyz="0" izz="0.0064"/>
    </inertial>
  </link>
  <joint name="wrist" type="revolute">
    <parent link="fore"/>
    <child link="hand"/>
    <origin xyz="0.28 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-2.6" upper="2.6" effort="5" velocity="5"/>
  </joint>
  <link name="hand">
    <inertial>
      <origin xyz="0.05 0 0" rpy="0 0 0"/>
      <mass value="0.35"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.00042"/>
    </inertial>
  </link>
  <joint name="tool0_joint" type="fixed">
    <parent link="hand"/>
    <child link="tool0"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool0"/>
</robot>
