<?xml version='1.0' encoding='UTF-8'?>
<robot name="fig12_B1">
  <!-- orthorobots: 3R orthogonal manipulator, modified DH (Khalil-Kleinfinger); d2=0.0 d3=4.0 r2=0.0 r3=0.0 d4=2.2 -->
  <link name="base_link">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="0.007840000000000001" ixy="0.0" ixz="0.0" iyy="0.007840000000000001" iyz="0.0" izz="0.007840000000000001"/>
    </inertial>
    <visual name="base_pedestal">
      <geometry>
        <cylinder radius="0.35000000000000003" length="0.42000000000000004"/>
      </geometry>
      <origin xyz="0.0 0.0 -0.42000000000000004" rpy="0.0 -0.0 0.0"/>
      <material name="base">
        <color rgba="0.55 0.55 0.55 1.0"/>
      </material>
    </visual>
  </link>
  <link name="link1">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="0.007840000000000001" ixy="0.0" ixz="0.0" iyy="0.007840000000000001" iyz="0.0" izz="0.007840000000000001"/>
    </inertial>
    <visual name="link1_axis">
      <geometry>
        <cylinder radius="0.22400000000000003" length="0.7000000000000001"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <material name="axis">
        <color rgba="0.3 0.3 0.3 1.0"/>
      </material>
    </visual>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="0.007840000000000001" ixy="0.0" ixz="0.0" iyy="0.007840000000000001" iyz="0.0" izz="0.007840000000000001"/>
    </inertial>
    <visual name="link2_axis">
      <geometry>
        <cylinder radius="0.22400000000000003" length="0.7000000000000001"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <material name="axis">
        <color rgba="0.3 0.3 0.3 1.0"/>
      </material>
    </visual>
    <visual name="link2_d">
      <geometry>
        <cylinder radius="0.14" length="4.0"/>
      </geometry>
      <origin xyz="2.0 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
      <material name="link">
        <color rgba="0.95 0.55 0.1 1.0"/>
      </material>
    </visual>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="0.007840000000000001" ixy="0.0" ixz="0.0" iyy="0.007840000000000001" iyz="0.0" izz="0.007840000000000001"/>
    </inertial>
    <visual name="link3_axis">
      <geometry>
        <cylinder radius="0.22400000000000003" length="0.7000000000000001"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <material name="axis">
        <color rgba="0.3 0.3 0.3 1.0"/>
      </material>
    </visual>
    <visual name="link3_d">
      <geometry>
        <cylinder radius="0.14" length="2.2"/>
      </geometry>
      <origin xyz="1.1 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
      <material name="link">
        <color rgba="0.95 0.55 0.1 1.0"/>
      </material>
    </visual>
  </link>
  <link name="tip">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="0.01"/>
      <inertia ixx="7.840000000000002e-05" ixy="0.0" ixz="0.0" iyy="7.840000000000002e-05" iyz="0.0" izz="7.840000000000002e-05"/>
    </inertial>
    <visual name="tip_ball">
      <geometry>
        <sphere radius="0.28"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <material name="tip">
        <color rgba="0.0 0.0 0.0 1.0"/>
      </material>
    </visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="100.0" velocity="10.0" lower="-6.283185307179586" upper="6.283185307179586"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.0 0.0 0.0" rpy="-1.5707963267948966 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="100.0" velocity="10.0" lower="-6.283185307179586" upper="6.283185307179586"/>
  </joint>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="4.0 0.0 0.0" rpy="1.5707963267948966 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="100.0" velocity="10.0" lower="-6.283185307179586" upper="6.283185307179586"/>
  </joint>
  <joint name="tip_joint" type="fixed">
    <parent link="link3"/>
    <child link="tip"/>
    <origin xyz="2.2 0.0 0.0" rpy="0.0 -0.0 0.0"/>
  </joint>
  <material name="link">
    <color rgba="0.95 0.55 0.1 1.0"/>
  </material>
  <material name="axis">
    <color rgba="0.3 0.3 0.3 1.0"/>
  </material>
  <material name="tip">
    <color rgba="0.0 0.0 0.0 1.0"/>
  </material>
  <material name="base">
    <color rgba="0.55 0.55 0.55 1.0"/>
  </material>
</robot>
