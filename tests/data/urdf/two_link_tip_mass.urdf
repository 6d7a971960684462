<?xml version="1.0"?>
<!-- A two-link arm in a vertical plane hanging down at zero (joints about x), welded to the
     world, with a weight on a fixed joint whose frame is at the last joint and whose mass is
     at the far end of the last link. -->
<robot name="two_link_weight">
  <link name="world"/>
  <joint name="base_weld" type="fixed">
    <parent link="world"/>
    <child link="base"/>
    <origin xyz="0 0 0.8" rpy="0 0 0"/>
    <axis xyz="0 0 0"/>
  </joint>
  <link name="base">
    <inertial>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="Joint1" type="revolute">
    <parent link="base"/>
    <child link="Link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.1416" upper="3.1416" effort="5" velocity="20"/>
  </joint>
  <link name="Link1">
    <inertial>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <mass value="0.523"/>
      <inertia ixx="0.00298" ixy="0" ixz="0" iyy="0.00301" iyz="0" izz="0.00011"/>
    </inertial>
  </link>
  <joint name="Joint2" type="revolute">
    <parent link="Link1"/>
    <child link="Link2"/>
    <origin xyz="0 0 -0.2" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.1416" upper="3.1416" effort="5" velocity="20"/>
  </joint>
  <link name="Link2">
    <inertial>
      <origin xyz="0 0 -0.09" rpy="0 0 0"/>
      <mass value="0.31"/>
      <inertia ixx="0.00102" ixy="0" ixz="0" iyy="0.00103" iyz="0" izz="0.00004"/>
    </inertial>
  </link>
  <joint name="Weight" type="fixed">
    <parent link="Link2"/>
    <child link="weight"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 0"/>
  </joint>
  <link name="weight">
    <inertial>
      <origin xyz="0 0 -0.2" rpy="0 0 0"/>
      <mass value="0.295"/>
      <inertia ixx="0.00005" ixy="0" ixz="0" iyy="0.00005" iyz="0" izz="0.00005"/>
    </inertial>
  </link>
</robot>
