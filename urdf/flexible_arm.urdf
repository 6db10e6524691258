<?xml version="1.0"?>
<robot xmlns:wbc="https://github.com/wbc-robotics/wbc/urdf" name="flexible_arm">
  <link name="base" />
  <link name="hub_link">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <mass value="1.0" />
      <inertia ixx="0.025" ixy="0.0" ixz="0.0" iyy="0.025" iyz="0.0" izz="0.05" />
    </inertial>
  </link>
  <link name="arm_seg0">
    <inertial>
      <origin xyz="0.03125 0.0 0.0" rpy="0.0 0.0 0.0" />
      <mass value="0.019625" />
      <inertia ixx="6.60708333333e-07" ixy="0.0" ixz="0.0" iyy="6.38834635417e-06" iyz="0.0" izz="6.38834635417e-06" />
    </inertial>
    <visual name="arm_seg0_visual">
      <geometry>
        <box size="0.0625 0.002 0.02" />
      </geometry>
      <origin xyz="0.03125 0.0 0.0" rpy="0.0 0.0 0.0" />
      <material name="steel">
        <color rgba="0.6 0.6 0.65 1.0" />
      </material>
    </visual>
  </link>
  <link name="arm_seg1">
    <inertial>
      <origin xyz="0.0625 0.0 0.0" rpy="0.0 0.0 0.0" />
      <mass value="0.03925" />
      <inertia ixx="1.32141666667e-06" ixy="0.0" ixz="0.0" iyy="5.11067708333e-05" iyz="0.0" izz="5.11067708333e-05" />
    </inertial>
    <visual name="arm_seg1_visual">
      <geometry>
        <box size="0.125 0.002 0.02" />
      </geometry>
      <origin xyz="0.0625 0.0 0.0" rpy="0.0 0.0 0.0" />
      <material name="steel">
        <color rgba="0.6 0.6 0.65 1.0" />
      </material>
    </visual>
  </link>
  <link name="arm_seg2">
    <inertial>
      <origin xyz="0.0625 0.0 0.0" rpy="0.0 0.0 0.0" />
      <mass value="0.03925" />
      <inertia ixx="1.32141666667e-06" ixy="0.0" ixz="0.0" iyy="5.11067708333e-05" iyz="0.0" izz="5.11067708333e-05" />
    </inertial>
    <visual name="arm_seg2_visual">
      <geometry>
        <box size="0.125 0.002 0.02" />
      </geometry>
      <origin xyz="0.0625 0.0 0.0" rpy="0.0 0.0 0.0" />
      <material name="steel">
        <color rgba="0.6 0.6 0.65 1.0" />
      </material>
    </visual>
  </link>
  <link name="arm_seg3">
    <inertial>
      <origin xyz="0.0625 0.0 0.0" rpy="0.0 0.0 0.0" />
      <mass value="0.03925" />
      <inertia ixx="1.32141666667e-06" ixy="0.0" ixz="0.0" iyy="5.11067708333e-05" iyz="0.0" izz="5.11067708333e-05" />
    </inertial>
    <visual name="arm_seg3_visual">
      <geometry>
        <box size="0.125 0.002 0.02" />
      </geometry>
      <origin xyz="0.0625 0.0 0.0" rpy="0.0 0.0 0.0" />
      <material name="steel">
        <color rgba="0.6 0.6 0.65 1.0" />
      </material>
    </visual>
  </link>
  <link name="arm_seg4">
    <inertial>
      <origin xyz="0.0625 0.0 0.0" rpy="0.0 0.0 0.0" />
      <mass value="0.03925" />
      <inertia ixx="1.32141666667e-06" ixy="0.0" ixz="0.0" iyy="5.11067708333e-05" iyz="0.0" izz="5.11067708333e-05" />
    </inertial>
    <visual name="arm_seg4_visual">
      <geometry>
        <box size="0.125 0.002 0.02" />
      </geometry>
      <origin xyz="0.0625 0.0 0.0" rpy="0.0 0.0 0.0" />
      <material name="steel">
        <color rgba="0.6 0.6 0.65 1.0" />
      </material>
    </visual>
  </link>
  <link name="arm_seg5">
    <inertial>
      <origin xyz="0.0625 0.0 0.0" rpy="0.0 0.0 0.0" />
      <mass value="0.03925" />
      <inertia ixx="1.32141666667e-06" ixy="0.0" ixz="0.0" iyy="5.11067708333e-05" iyz="0.0" izz="5.11067708333e-05" />
    </inertial>
    <visual name="arm_seg5_visual">
      <geometry>
        <box size="0.125 0.002 0.02" />
      </geometry>
      <origin xyz="0.0625 0.0 0.0" rpy="0.0 0.0 0.0" />
      <material name="steel">
        <color rgba="0.6 0.6 0.65 1.0" />
      </material>
    </visual>
  </link>
  <link name="arm_seg6">
    <inertial>
      <origin xyz="0.0625 0.0 0.0" rpy="0.0 0.0 0.0" />
      <mass value="0.03925" />
      <inertia ixx="1.32141666667e-06" ixy="0.0" ixz="0.0" iyy="5.11067708333e-05" iyz="0.0" izz="5.11067708333e-05" />
    </inertial>
    <visual name="arm_seg6_visual">
      <geometry>
        <box size="0.125 0.002 0.02" />
      </geometry>
      <origin xyz="0.0625 0.0 0.0" rpy="0.0 0.0 0.0" />
      <material name="steel">
        <color rgba="0.6 0.6 0.65 1.0" />
      </material>
    </visual>
  </link>
  <link name="arm_seg7">
    <inertial>
      <origin xyz="0.0625 0.0 0.0" rpy="0.0 0.0 0.0" />
      <mass value="0.03925" />
      <inertia ixx="1.32141666667e-06" ixy="0.0" ixz="0.0" iyy="5.11067708333e-05" iyz="0.0" izz="5.11067708333e-05" />
    </inertial>
    <visual name="arm_seg7_visual">
      <geometry>
        <box size="0.125 0.002 0.02" />
      </geometry>
      <origin xyz="0.0625 0.0 0.0" rpy="0.0 0.0 0.0" />
      <material name="steel">
        <color rgba="0.6 0.6 0.65 1.0" />
      </material>
    </visual>
  </link>
  <link name="arm_seg8">
    <inertial>
      <origin xyz="0.0605812475557 0.0 0.0" rpy="0.0 0.0 0.0" />
      <mass value="0.319625" />
      <inertia ixx="6.60708333333e-07" ixy="0.0" ixz="0.0" iyy="2.43766505192e-05" iyz="0.0" izz="2.43766505192e-05" />
    </inertial>
    <visual name="arm_seg8_visual">
      <geometry>
        <box size="0.0625 0.002 0.02" />
      </geometry>
      <origin xyz="0.03125 0.0 0.0" rpy="0.0 0.0 0.0" />
      <material name="steel">
        <color rgba="0.6 0.6 0.65 1.0" />
      </material>
    </visual>
  </link>
  <link name="arm_tip" />
  <joint name="hub" type="revolute">
    <parent link="base" />
    <child link="hub_link" />
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
    <axis xyz="0.0 0.0 1.0" />
    <limit effort="10.0" velocity="10.0" lower="-3.14159265359" upper="3.14159265359" />
  </joint>
  <joint name="arm_mount" type="fixed">
    <parent link="hub_link" />
    <child link="arm_seg0" />
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
  </joint>
  <joint name="arm_flex1_bend" type="revolute">
    <parent link="arm_seg0" />
    <child link="arm_seg1" />
    <origin xyz="0.0625 0.0 0.0" rpy="0.0 0.0 0.0" />
    <axis xyz="0.0 0.0 1.0" />
    <limit effort="0.0" velocity="100.0" lower="-3.14159265359" upper="3.14159265359" />
  </joint>
  <joint name="arm_flex2_bend" type="revolute">
    <parent link="arm_seg1" />
    <child link="arm_seg2" />
    <origin xyz="0.125 0.0 0.0" rpy="0.0 0.0 0.0" />
    <axis xyz="0.0 0.0 1.0" />
    <limit effort="0.0" velocity="100.0" lower="-3.14159265359" upper="3.14159265359" />
  </joint>
  <joint name="arm_flex3_bend" type="revolute">
    <parent link="arm_seg2" />
    <child link="arm_seg3" />
    <origin xyz="0.125 0.0 0.0" rpy="0.0 0.0 0.0" />
    <axis xyz="0.0 0.0 1.0" />
    <limit effort="0.0" velocity="100.0" lower="-3.14159265359" upper="3.14159265359" />
  </joint>
  <joint name="arm_flex4_bend" type="revolute">
    <parent link="arm_seg3" />
    <child link="arm_seg4" />
    <origin xyz="0.125 0.0 0.0" rpy="0.0 0.0 0.0" />
    <axis xyz="0.0 0.0 1.0" />
    <limit effort="0.0" velocity="100.0" lower="-3.14159265359" upper="3.14159265359" />
  </joint>
  <joint name="arm_flex5_bend" type="revolute">
    <parent link="arm_seg4" />
    <child link="arm_seg5" />
    <origin xyz="0.125 0.0 0.0" rpy="0.0 0.0 0.0" />
    <axis xyz="0.0 0.0 1.0" />
    <limit effort="0.0" velocity="100.0" lower="-3.14159265359" upper="3.14159265359" />
  </joint>
  <joint name="arm_flex6_bend" type="revolute">
    <parent link="arm_seg5" />
    <child link="arm_seg6" />
    <origin xyz="0.125 0.0 0.0" rpy="0.0 0.0 0.0" />
    <axis xyz="0.0 0.0 1.0" />
    <limit effort="0.0" velocity="100.0" lower="-3.14159265359" upper="3.14159265359" />
  </joint>
  <joint name="arm_flex7_bend" type="revolute">
    <parent link="arm_seg6" />
    <child link="arm_seg7" />
    <origin xyz="0.125 0.0 0.0" rpy="0.0 0.0 0.0" />
    <axis xyz="0.0 0.0 1.0" />
    <limit effort="0.0" velocity="100.0" lower="-3.14159265359" upper="3.14159265359" />
  </joint>
  <joint name="arm_flex8_bend" type="revolute">
    <parent link="arm_seg7" />
    <child link="arm_seg8" />
    <origin xyz="0.125 0.0 0.0" rpy="0.0 0.0 0.0" />
    <axis xyz="0.0 0.0 1.0" />
    <limit effort="0.0" velocity="100.0" lower="-3.14159265359" upper="3.14159265359" />
  </joint>
  <joint name="arm_tip_joint" type="fixed">
    <parent link="arm_seg8" />
    <child link="arm_tip" />
    <origin xyz="0.0625 0.0 0.0" rpy="0.0 0.0 0.0" />
  </joint>
  <wbc:elastic joint="arm_flex1_bend" stiffness="22.4" damping="0.0943731635337" rest="0.0" />
  <wbc:elastic joint="arm_flex2_bend" stiffness="22.4" damping="0.0943731635337" rest="0.0" />
  <wbc:elastic joint="arm_flex3_bend" stiffness="22.4" damping="0.0943731635337" rest="0.0" />
  <wbc:elastic joint="arm_flex4_bend" stiffness="22.4" damping="0.0943731635337" rest="0.0" />
  <wbc:elastic joint="arm_flex5_bend" stiffness="22.4" damping="0.0943731635337" rest="0.0" />
  <wbc:elastic joint="arm_flex6_bend" stiffness="22.4" damping="0.0943731635337" rest="0.0" />
  <wbc:elastic joint="arm_flex7_bend" stiffness="22.4" damping="0.0943731635337" rest="0.0" />
  <wbc:elastic joint="arm_flex8_bend" stiffness="22.4" damping="0.0943731635337" rest="0.0" />
</robot>
