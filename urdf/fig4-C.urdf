<?xml version='1.0' encoding='UTF-8'?>
<robot name="fig4_C">
  <!-- orthorobots: 3R orthogonal manipulator, modified DH (Khalil-Kleinfinger); d2=0.0 d3=0.0 r2=1.0 r3=0.0 d4=1.5 -->
  <link name="base_link">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0011025000000000004" ixy="0.0" ixz="0.0" iyy="0.0011025000000000004" iyz="0.0" izz="0.0011025000000000004"/>
    </inertial>
    <visual name="base_pedestal">
      <geometry>
        <cylinder radius="0.13125" length="0.15750000000000003"/>
      </geometry>
      <origin xyz="0.0 0.0 -0.15750000000000003" rpy="0.0 -0.0 0.0"/>
      <material name="base">
        <color rgba="0.55 0.55 0.55 1.0"/>
      </material>
    </visual>
  </link>
  <link name="link1">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0011025000000000004" ixy="0.0" ixz="0.0" iyy="0.0011025000000000004" iyz="0.0" izz="0.0011025000000000004"/>
    </inertial>
    <visual name="link1_axis">
      <geometry>
        <cylinder radius="0.08400000000000002" length="0.2625"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <material name="axis">
        <color rgba="0.3 0.3 0.3 1.0"/>
      </material>
    </visual>
    <visual name="link1_r">
      <geometry>
        <cylinder radius="0.052500000000000005" length="1.0"/>
      </geometry>
      <origin xyz="0.0 0.5 0.0" rpy="-1.5707963267948966 -0.0 0.0"/>
      <material name="link">
        <color rgba="0.95 0.55 0.1 1.0"/>
      </material>
    </visual>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0011025000000000004" ixy="0.0" ixz="0.0" iyy="0.0011025000000000004" iyz="0.0" izz="0.0011025000000000004"/>
    </inertial>
    <visual name="link2_axis">
      <geometry>
        <cylinder radius="0.08400000000000002" length="0.2625"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <material name="axis">
        <color rgba="0.3 0.3 0.3 1.0"/>
      </material>
    </visual>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0011025000000000004" ixy="0.0" ixz="0.0" iyy="0.0011025000000000004" iyz="0.0" izz="0.0011025000000000004"/>
    </inertial>
    <visual name="link3_axis">
      <geometry>
        <cylinder radius="0.08400000000000002" length="0.2625"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <material name="axis">
        <color rgba="0.3 0.3 0.3 1.0"/>
      </material>
    </visual>
    <visual name="link3_d">
      <geometry>
        <cylinder radius="0.052500000000000005" length="1.5"/>
      </geometry>
      <origin xyz="0.75 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
      <material name="link">
        <color rgba="0.95 0.55 0.1 1.0"/>
      </material>
    </visual>
  </link>
  <link name="tip">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="0.01"/>
      <inertia ixx="1.1025000000000004e-05" ixy="0.0" ixz="0.0" iyy="1.1025000000000004e-05" iyz="0.0" izz="1.1025000000000004e-05"/>
    </inertial>
    <visual name="tip_ball">
      <geometry>
        <sphere radius="0.10500000000000001"/>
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
    <origin xyz="0.0 1.0 0.0" rpy="-1.5707963267948966 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="100.0" velocity="10.0" lower="-6.283185307179586" upper="6.283185307179586"/>
  </joint>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948966 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="100.0" velocity="10.0" lower="-6.283185307179586" upper="6.283185307179586"/>
  </joint>
  <joint name="tip_joint" type="fixed">
    <parent link="link3"/>
    <child link="tip"/>
    <origin xyz="1.5 0.0 0.0" rpy="0.0 -0.0 0.0"/>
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
