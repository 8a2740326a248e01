<?xml version="1.0"?>
<!-- An RRP SCARA (n = m = 3, task x, y, z): two vertical revolute joints and a
     vertical prismatic quill on which gravity acts. It exercises what real URDFs
     contain: an inertial origin with non-zero rpy (link2's tensor is given in a
     rotated frame), a fixed joint between two moving links (link2 → quill_mount,
     which carries the quill's drive), joint damping, and a massless tool frame. 
     Collision geometry (detection only, src/geometry.rs): a column r = 8 cm up to
     5 cm below the shoulder, links 1 and 2 as boxes, the quill as a cylinder r = 1.5 cm. -->
<robot name="rrp">
  <link name="base_link">
    <collision>
      <origin xyz="0 0 0.275" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.55"/></geometry>
    </collision>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.6" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" effort="80" velocity="6"/>
    <dynamics damping="0.05" friction="0"/>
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
    <limit lower="-2.6" upper="2.6" effort="40" velocity="8"/>
    <dynamics damping="0.05" friction="0"/>
  </joint>
  <link name="link2">
    <inertial>
      <!-- principal frame turned 90° about z and tilted 0.1 rad about x -->
      <origin xyz="0.15 0.01 -0.02" rpy="0.1 0 1.5707963267948966"/>
      <mass value="2"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.02"/>
    </inertial>
    <collision>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <geometry><box size="0.3 0.05 0.04"/></geometry>
    </collision>
  </link>
  <joint name="quill_mount_joint" type="fixed">
    <parent link="link2"/>
    <child link="quill_mount"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
  </joint>
  <link name="quill_mount">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.0006"/>
    </inertial>
  </link>
  <joint name="quill" type="prismatic">
    <parent link="quill_mount"/>
    <child link="quill_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.25" upper="0.05" effort="100" velocity="1"/>
    <dynamics damping="0.5" friction="0"/>
  </joint>
  <link name="quill_link">
    <inertial>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0035" ixy="0" ixz="0" iyy="0.0035" iyz="0" izz="0.0002"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.015" length="0.2"/></geometry>
    </collision>
  </link>
  <joint name="tool_mount" type="fixed">
    <parent link="quill_link"/>
    <child link="tool"/>
    <origin xyz="0 0 -0.2" rpy="0 0 0"/>
  </joint>
  <link name="tool"/>
</robot>
