<?xml version="1.0"?>
<!-- A revolute-revolute-revolute arm in the style of the ROS Gazebo demo robots: a world link,
     a base column welded to it, three links whose inertials sit at their centres of mass,
     a laser scanner and a camera fixed on the last link. The third joint turns about -y. -->
<robot name="rrrbot">
  <link name="world"/>

  <joint name="fixed" type="fixed">
    <parent link="world"/>
    <child link="link1"/>
  </joint>

  <link name="link1">
    <collision>
      <origin xyz="0 0 1" rpy="0 0 0"/>
      <geometry><box size="0.1 0.1 2"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 1" rpy="0 0 0"/>
      <geometry><box size="0.1 0.1 2"/></geometry>
      <material name="orange"/>
    </visual>
    <inertial>
      <origin xyz="0 0 1" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.334167" ixy="0.0" ixz="0.0" iyy="0.334167" iyz="0.0" izz="0.001667"/>
    </inertial>
  </link>

  <joint name="joint1" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0.1 1.95" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <dynamics damping="0.7"/>
  </joint>

  <link name="link2">
    <collision>
      <origin xyz="0 0 0.45" rpy="0 0 0"/>
      <geometry><box size="0.1 0.1 1"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0.45" rpy="0 0 0"/>
      <geometry><box size="0.1 0.1 1"/></geometry>
      <material name="black"/>
    </visual>
    <inertial>
      <origin xyz="0 0 0.45" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.101" ixy="0.0" ixz="0.0" iyy="0.1012" iyz="0.0" izz="0.002"/>
    </inertial>
  </link>

  <joint name="joint2" type="continuous">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 0.1 0.9" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <dynamics damping="0.7"/>
  </joint>

  <link name="link3">
    <collision>
      <origin xyz="0 0 0.35" rpy="0 0 0"/>
      <geometry><box size="0.1 0.1 0.8"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0.35" rpy="0 0 0"/>
      <geometry><box size="0.1 0.1 0.8"/></geometry>
      <material name="orange"/>
    </visual>
    <inertial>
      <origin xyz="0 0 0.35" rpy="0 0.3 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.0433" ixy="0.0" ixz="0.0" iyy="0.0441" iyz="0.0" izz="0.0013"/>
    </inertial>
  </link>

  <joint name="joint3" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0 0.1 0.7" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit effort="30" velocity="3.0" lower="-3.14" upper="3.14"/>
  </joint>

  <link name="link4">
    <visual>
      <origin xyz="0 0 0.25" rpy="0 0 0"/>
      <geometry><box size="0.08 0.08 0.5"/></geometry>
    </visual>
    <inertial>
      <origin xyz="0 0 0.22" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0105" ixy="0.0" ixz="0.0" iyy="0.0107" iyz="0.0" izz="0.0005"/>
    </inertial>
  </link>

  <joint name="hokuyo_joint" type="fixed">
    <axis xyz="0 1 0"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/>
    <parent link="link4"/>
    <child link="hokuyo_link"/>
  </joint>

  <link name="hokuyo_link">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.1 0.1 0.1"/></geometry>
    </visual>
    <inertial>
      <mass value="1e-5"/>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/>
    </inertial>
  </link>

  <joint name="camera_joint" type="fixed">
    <axis xyz="0 1 0"/>
    <origin xyz="0 0 0.45" rpy="0 0 0"/>
    <parent link="link4"/>
    <child link="camera_link"/>
  </joint>

  <link name="camera_link">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.05 0.05 0.05"/></geometry>
    </visual>
    <inertial>
      <mass value="1e-5"/>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/>
    </inertial>
  </link>

  <joint name="camera_optical_joint" type="fixed">
    <origin xyz="0 0 0" rpy="-1.5708 0 -1.5708"/>
    <parent link="camera_link"/>
    <child link="camera_link_optical"/>
  </joint>

  <link name="camera_link_optical"/>
</robot>
