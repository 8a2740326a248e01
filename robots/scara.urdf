<?xml version="1.0"?>
<!-- A 2R SCARA with vertical joint axes (DESIGN §1): l1 = 0.4 m, l2 = 0.3 m.
     Link 1: m1 = 3 kg, COM 0.2 m along the link, I1 = 0.05 kg·m² about its COM (vertical axis).
     Link 2: m2 = 2 kg, COM 0.15 m along the link, I2 = 0.02 kg·m².
     The tool point is the origin of link "tool", 0.3 m along link 2 (a fixed joint).
     No <dynamics damping>: the joints are frictionless unless a scenario adds friction. 
     Collision geometry (detection only, src/geometry.rs): a column r = 8 cm up to
     5 cm below the shoulder, and links as boxes 0.4 × 0.06 × 0.05 m and 0.3 × 0.05 × 0.04 m
     along x. -->
<robot name="scara">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.25"/>
      <mass value="10"/>
      <inertia ixx="0.3" ixy="0" ixz="0" iyy="0.3" iyz="0" izz="0.05"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.45"/></geometry>
    </collision>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" effort="60" velocity="6"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="3"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.05"/>
    </inertial>
    <collision>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <geometry><box size="0.4 0.06 0.05"/></geometry>
    </collision>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="30" velocity="8"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/>
    </inertial>
    <collision>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <geometry><box size="0.3 0.05 0.04"/></geometry>
    </collision>
  </link>
  <joint name="tool_mount" type="fixed">
    <parent link="link2"/>
    <child link="tool"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool"/>
</robot>
