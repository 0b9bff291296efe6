<?xml version="1.0"?>
<!-- PushBot: planar hovercraft with two 2-DoF arms, 0.666 kg in total (DESIGN.md section 5).
     Sized by dynamic similarity with the Ballbot (L ~ 0.19): reach 0.14 m (shoulder to knob centre). -->
<robot name="pushbot">
  <link name="world">

  </link>
  <joint name="base_x" type="prismatic">
    <parent link="world"/>
    <child link="base_x_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-100" upper="100" effort="0" velocity="100"/>
  </joint>
  <link name="base_x_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-06" ixy="0" ixz="0" iyy="1e-06" iyz="0" izz="1e-06"/>
    </inertial>
  </link>
  <joint name="base_y" type="prismatic">
    <parent link="base_x_link"/>
    <child link="base_y_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-100" upper="100" effort="0" velocity="100"/>
  </joint>
  <link name="base_y_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-06" ixy="0" ixz="0" iyy="1e-06" iyz="0" izz="1e-06"/>
    </inertial>
  </link>
  <joint name="base_yaw" type="continuous">
    <parent link="base_y_link"/>
    <child link="body"/>
    <origin xyz="0 0 0.03" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0" effort="0" velocity="100"/>
  </joint>
  <link name="body">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.498"/>
      <inertia ixx="0.0011122" ixy="0" ixz="0" iyy="0.0011122" iyz="0" izz="0.0020169"/>
    </inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.09" length="0.05"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.09" length="0.05"/></geometry></collision>
  </link>
  <joint name="r_shoulder" type="revolute">
    <parent link="body"/>
    <child link="r_upper_arm"/>
    <origin xyz="0 -0.09 0.035" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="10.0" velocity="20"/>
  </joint>
  <link name="r_upper_arm">
    <inertial>
      <origin xyz="0.0375 0 0" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="1.28e-06" ixy="0" ixz="0" iyy="1.875e-05" iyz="0" izz="1.875e-05"/>
    </inertial>
    <visual><origin xyz="0.0375 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.008" length="0.075"/></geometry></visual>
    <collision><origin xyz="0.0375 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.008" length="0.075"/></geometry></collision>
  </link>
  <joint name="r_elbow" type="revolute">
    <parent link="r_upper_arm"/>
    <child link="r_forearm"/>
    <origin xyz="0.075 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="10.0" velocity="20"/>
  </joint>
  <link name="r_forearm">
    <inertial>
      <origin xyz="0.0325 0 0" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="9.6e-07" ixy="0" ixz="0" iyy="1.05625e-05" iyz="0" izz="1.05625e-05"/>
    </inertial>
    <visual><origin xyz="0.0325 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.008" length="0.065"/></geometry></visual>
    <collision><origin xyz="0.0325 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.008" length="0.065"/></geometry></collision>
  </link>
  <joint name="r_knob_mount" type="fixed">
    <parent link="r_forearm"/>
    <child link="r_knob"/>
    <origin xyz="0.065 0 0" rpy="0 0 0"/>
  </joint>
  <link name="r_knob">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.013"/>
      <inertia ixx="1.17e-06" ixy="0" ixz="0" iyy="1.17e-06" iyz="0" izz="1.17e-06"/>
    </inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.015"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.015"/></geometry></collision>
  </link>
  <joint name="l_shoulder" type="revolute">
    <parent link="body"/>
    <child link="l_upper_arm"/>
    <origin xyz="0 0.09 0.035" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="10.0" velocity="20"/>
  </joint>
  <link name="l_upper_arm">
    <inertial>
      <origin xyz="0.0375 0 0" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="1.28e-06" ixy="0" ixz="0" iyy="1.875e-05" iyz="0" izz="1.875e-05"/>
    </inertial>
    <visual><origin xyz="0.0375 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.008" length="0.075"/></geometry></visual>
    <collision><origin xyz="0.0375 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.008" length="0.075"/></geometry></collision>
  </link>
  <joint name="l_elbow" type="revolute">
    <parent link="l_upper_arm"/>
    <child link="l_forearm"/>
    <origin xyz="0.075 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="10.0" velocity="20"/>
  </joint>
  <link name="l_forearm">
    <inertial>
      <origin xyz="0.0325 0 0" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="9.6e-07" ixy="0" ixz="0" iyy="1.05625e-05" iyz="0" izz="1.05625e-05"/>
    </inertial>
    <visual><origin xyz="0.0325 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.008" length="0.065"/></geometry></visual>
    <collision><origin xyz="0.0325 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.008" length="0.065"/></geometry></collision>
  </link>
  <joint name="l_knob_mount" type="fixed">
    <parent link="l_forearm"/>
    <child link="l_knob"/>
    <origin xyz="0.065 0 0" rpy="0 0 0"/>
  </joint>
  <link name="l_knob">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.013"/>
      <inertia ixx="1.17e-06" ixy="0" ixz="0" iyy="1.17e-06" iyz="0" izz="1.17e-06"/>
    </inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.015"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.015"/></geometry></collision>
  </link>
</robot>
