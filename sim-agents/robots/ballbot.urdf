<?xml version="1.0"?>
<!-- Ballbot: a body balancing on a 0.1058 m ball, two 7-DoF arms, 94.952 kg in total (DESIGN.md section 5).
     The ball drive is a spherical joint at the ball centre (lean and a controllable yaw).
     The ball is the root link; the simulator gives it a free joint on the floor. -->
<robot name="ballbot">
  <link name="ball">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.4"/>
      <inertia ixx="0.0107459" ixy="0" ixz="0" iyy="0.0107459" iyz="0" izz="0.0107459"/>
    </inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.1058"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.1058"/></geometry></collision>
  </link>
  <joint name="ball_drive" type="spherical">
    <parent link="ball"/>
    <child link="body"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="body">
    <inertial>
      <origin xyz="0 0 0.69" rpy="0 0 0"/>
      <mass value="65.552"/>
      <inertia ixx="13.1646" ixy="0" ixz="0" iyy="13.1646" iyz="0" izz="1.748"/>
    </inertial>
    <visual><origin xyz="0 0 0.75" rpy="0 0 0"/><geometry><cylinder radius="0.2" length="1.3"/></geometry></visual>
    <collision><origin xyz="0 0 0.75" rpy="0 0 0"/><geometry><cylinder radius="0.2" length="1.3"/></geometry></collision>
  </link>
  <joint name="r_sh_pitch" type="revolute">
    <parent link="body"/>
    <child link="r_sh1"/>
    <origin xyz="0 -0.22 1.324" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.0" upper="3.0" effort="150" velocity="6"/>
  </joint>
  <link name="r_sh1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.0015" ixy="0" ixz="0" iyy="0.0015" iyz="0" izz="0.0015"/>
    </inertial>
  </link>
  <joint name="r_sh_roll" type="revolute">
    <parent link="r_sh1"/>
    <child link="r_sh2"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.0" upper="3.0" effort="150" velocity="6"/>
  </joint>
  <link name="r_sh2">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.0015" ixy="0" ixz="0" iyy="0.0015" iyz="0" izz="0.0015"/>
    </inertial>
  </link>
  <joint name="r_sh_yaw" type="revolute">
    <parent link="r_sh2"/>
    <child link="r_upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="150" velocity="6"/>
  </joint>
  <link name="r_upper_arm">
    <inertial>
      <origin xyz="0 0 -0.16" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.036963" ixy="0" ixz="0" iyy="0.036963" iyz="0" izz="0.005"/>
    </inertial>
    <visual><origin xyz="0 0 -0.1665" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.333"/></geometry></visual>
    <collision><origin xyz="0 0 -0.1665" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.333"/></geometry></collision>
  </link>
  <joint name="r_elbow" type="revolute">
    <parent link="r_upper_arm"/>
    <child link="r_forearm"/>
    <origin xyz="0 0 -0.333" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.0" upper="3.0" effort="150" velocity="6"/>
  </joint>
  <link name="r_forearm">
    <inertial>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.0105062" ixy="0" ixz="0" iyy="0.0105062" iyz="0" izz="0.0030375"/>
    </inertial>
    <visual><origin xyz="0 0 -0.1025" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.205"/></geometry></visual>
    <collision><origin xyz="0 0 -0.1025" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.205"/></geometry></collision>
  </link>
  <joint name="r_wr_yaw" type="revolute">
    <parent link="r_forearm"/>
    <child link="r_wr1"/>
    <origin xyz="0 0 -0.205" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="150" velocity="6"/>
  </joint>
  <link name="r_wr1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="r_wr_pitch" type="revolute">
    <parent link="r_wr1"/>
    <child link="r_wr2"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.0" upper="3.0" effort="150" velocity="6"/>
  </joint>
  <link name="r_wr2">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="r_wr_roll" type="revolute">
    <parent link="r_wr2"/>
    <child link="r_hand"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.0" upper="3.0" effort="150" velocity="6"/>
  </joint>
  <link name="r_hand">
    <inertial>
      <origin xyz="0 0 -0.13" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.00589633" ixy="0" ixz="0" iyy="0.00589633" iyz="0" izz="0.00045"/>
    </inertial>
    <visual><origin xyz="0 0 -0.133" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.266"/></geometry></visual>
    <collision><origin xyz="0 0 -0.133" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.266"/></geometry></collision>
  </link>
  <joint name="r_knob_slide" type="prismatic">
    <parent link="r_hand"/>
    <child link="r_knob"/>
    <origin xyz="0 0 -0.266" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.01" upper="0.04" effort="0" velocity="10"/>
  </joint>
  <link name="r_knob">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.00032" ixy="0" ixz="0" iyy="0.00032" iyz="0" izz="0.00032"/>
    </inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.04"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.04"/></geometry></collision>
  </link>
  <joint name="l_sh_pitch" type="revolute">
    <parent link="body"/>
    <child link="l_sh1"/>
    <origin xyz="0 0.22 1.324" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.0" upper="3.0" effort="150" velocity="6"/>
  </joint>
  <link name="l_sh1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.0015" ixy="0" ixz="0" iyy="0.0015" iyz="0" izz="0.0015"/>
    </inertial>
  </link>
  <joint name="l_sh_roll" type="revolute">
    <parent link="l_sh1"/>
    <child link="l_sh2"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.0" upper="3.0" effort="150" velocity="6"/>
  </joint>
  <link name="l_sh2">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.0015" ixy="0" ixz="0" iyy="0.0015" iyz="0" izz="0.0015"/>
    </inertial>
  </link>
  <joint name="l_sh_yaw" type="revolute">
    <parent link="l_sh2"/>
    <child link="l_upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="150" velocity="6"/>
  </joint>
  <link name="l_upper_arm">
    <inertial>
      <origin xyz="0 0 -0.16" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.036963" ixy="0" ixz="0" iyy="0.036963" iyz="0" izz="0.005"/>
    </inertial>
    <visual><origin xyz="0 0 -0.1665" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.333"/></geometry></visual>
    <collision><origin xyz="0 0 -0.1665" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.333"/></geometry></collision>
  </link>
  <joint name="l_elbow" type="revolute">
    <parent link="l_upper_arm"/>
    <child link="l_forearm"/>
    <origin xyz="0 0 -0.333" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.0" upper="3.0" effort="150" velocity="6"/>
  </joint>
  <link name="l_forearm">
    <inertial>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.0105062" ixy="0" ixz="0" iyy="0.0105062" iyz="0" izz="0.0030375"/>
    </inertial>
    <visual><origin xyz="0 0 -0.1025" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.205"/></geometry></visual>
    <collision><origin xyz="0 0 -0.1025" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.205"/></geometry></collision>
  </link>
  <joint name="l_wr_yaw" type="revolute">
    <parent link="l_forearm"/>
    <child link="l_wr1"/>
    <origin xyz="0 0 -0.205" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="150" velocity="6"/>
  </joint>
  <link name="l_wr1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="l_wr_pitch" type="revolute">
    <parent link="l_wr1"/>
    <child link="l_wr2"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.0" upper="3.0" effort="150" velocity="6"/>
  </joint>
  <link name="l_wr2">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="l_wr_roll" type="revolute">
    <parent link="l_wr2"/>
    <child link="l_hand"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.0" upper="3.0" effort="150" velocity="6"/>
  </joint>
  <link name="l_hand">
    <inertial>
      <origin xyz="0 0 -0.13" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.00589633" ixy="0" ixz="0" iyy="0.00589633" iyz="0" izz="0.00045"/>
    </inertial>
    <visual><origin xyz="0 0 -0.133" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.266"/></geometry></visual>
    <collision><origin xyz="0 0 -0.133" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.266"/></geometry></collision>
  </link>
  <joint name="l_knob_slide" type="prismatic">
    <parent link="l_hand"/>
    <child link="l_knob"/>
    <origin xyz="0 0 -0.266" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.01" upper="0.04" effort="0" velocity="10"/>
  </joint>
  <link name="l_knob">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.00032" ixy="0" ixz="0" iyy="0.00032" iyz="0" izz="0.00032"/>
    </inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.04"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.04"/></geometry></collision>
  </link>
</robot>
