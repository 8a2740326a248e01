<?xml version="1.0" encoding="utf-8"?>
<!-- A SCARA (RRP, n = m = 3) written the way manufacturers' description
     packages write their arms, to exercise what such files contain: a
     `world` link and a fixed joint placing the robot on its pedestal, fixed
     joints for the column, the quill housing, the flange and the tool frame
     (`tool0`), inertial frames rotated away from the link frames (rpy ≠ 0),
     mesh files for the visuals (never read: tsm-testbed uses the inertials
     and the joints only), materials, limits with effort and velocity, and
     joint damping. The numbers are those of a small 0.55 m-reach SCARA; every
     inertia tensor is positive definite and meets the triangle inequality in
     its own (rotated) frame.
     Link 1: 4.2 kg, l1 = 0.325 m; link 2: 2.6 kg, l2 = 0.225 m to the quill;
     quill: 0.9 kg, stroke 0 … 0.18 m downwards (axis −z), gravity acts on it. -->
<robot name="vendor_scara">
  <material name="vendor_white">
    <color rgba="0.92 0.92 0.92 1"/>
  </material>
  <material name="vendor_grey">
    <color rgba="0.35 0.35 0.38 1"/>
  </material>

  <link name="world"/>
  <joint name="world_to_pedestal" type="fixed">
    <parent link="world"/>
    <child link="pedestal"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
  </joint>
  <link name="pedestal">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <mesh filename="package://vendor_scara_description/meshes/visual/pedestal.dae"/>
      </geometry>
      <material name="vendor_grey"/>
    </visual>
  </link>
  <joint name="pedestal_to_base" type="fixed">
    <parent link="pedestal"/>
    <child link="base_link"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
  </joint>
  <link name="base_link">
    <inertial>
      <!-- fixed to the world: carried by the pedestal, ignored by the dynamics -->
      <origin xyz="0 0 0.12" rpy="0 0 0"/>
      <mass value="9.5"/>
      <inertia ixx="0.09" ixy="0" ixz="0" iyy="0.09" iyz="0" izz="0.05"/>
    </inertial>
    <visual>
      <geometry>
        <mesh filename="package://vendor_scara_description/meshes/visual/base_link.dae" scale="0.001 0.001 0.001"/>
      </geometry>
      <material name="vendor_white"/>
    </visual>
  </link>
  <joint name="base_to_column" type="fixed">
    <parent link="base_link"/>
    <child link="column"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
  </joint>
  <link name="column">
    <visual>
      <geometry>
        <mesh filename="package://vendor_scara_description/meshes/visual/column.dae" scale="0.001 0.001 0.001"/>
      </geometry>
      <material name="vendor_white"/>
    </visual>
  </link>

  <joint name="joint_1" type="revolute">
    <parent link="column"/>
    <child link="link_1"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.53" upper="2.53" effort="45" velocity="7.3"/>
    <dynamics damping="0.08" friction="0"/>
  </joint>
  <link name="link_1">
    <inertial>
      <!-- principal frame turned 0.12 rad about z: the casting is asymmetric -->
      <origin xyz="0.14 0.004 0.03" rpy="0 0 0.12"/>
      <mass value="4.2"/>
      <inertia ixx="0.011" ixy="0" ixz="0" iyy="0.046" iyz="0" izz="0.05"/>
    </inertial>
    <visual>
      <geometry>
        <mesh filename="package://vendor_scara_description/meshes/visual/link_1.dae" scale="0.001 0.001 0.001"/>
      </geometry>
      <material name="vendor_white"/>
    </visual>
  </link>

  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0.325 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.44" upper="2.44" effort="22" velocity="9.4"/>
    <dynamics damping="0.05" friction="0"/>
  </joint>
  <link name="link_2">
    <inertial>
      <!-- tilted 0.05 rad about x and turned −0.2 rad about z -->
      <origin xyz="0.1 -0.006 -0.015" rpy="0.05 0 -0.2"/>
      <mass value="2.6"/>
      <inertia ixx="0.006" ixy="0.0004" ixz="0" iyy="0.02" iyz="0" izz="0.022"/>
    </inertial>
    <visual>
      <geometry>
        <mesh filename="package://vendor_scara_description/meshes/visual/link_2.dae" scale="0.001 0.001 0.001"/>
      </geometry>
      <material name="vendor_white"/>
    </visual>
  </link>
  <joint name="link_2_to_quill_housing" type="fixed">
    <parent link="link_2"/>
    <child link="quill_housing"/>
    <origin xyz="0.225 0 0" rpy="0 0 0"/>
  </joint>
  <link name="quill_housing">
    <inertial>
      <!-- the quill's ball screw and motor, carried by link 2 -->
      <origin xyz="-0.02 0 0.06" rpy="0 0 0.3"/>
      <mass value="0.7"/>
      <inertia ixx="0.0009" ixy="0" ixz="0" iyy="0.0011" iyz="0" izz="0.0005"/>
    </inertial>
    <visual>
      <geometry>
        <mesh filename="package://vendor_scara_description/meshes/visual/quill_housing.dae" scale="0.001 0.001 0.001"/>
      </geometry>
      <material name="vendor_grey"/>
    </visual>
  </link>

  <joint name="joint_3" type="prismatic">
    <parent link="quill_housing"/>
    <child link="quill"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0" upper="0.18" effort="150" velocity="1.1"/>
    <dynamics damping="0.4" friction="0"/>
  </joint>
  <link name="quill">
    <inertial>
      <!-- a rod along the joint axis: the tensor is given along its own x, turned onto z -->
      <origin xyz="0 0 -0.09" rpy="0 1.5707963267948966 0"/>
      <mass value="0.9"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0025" iyz="0" izz="0.0025"/>
    </inertial>
    <visual>
      <geometry>
        <mesh filename="package://vendor_scara_description/meshes/visual/quill.dae" scale="0.001 0.001 0.001"/>
      </geometry>
      <material name="vendor_grey"/>
    </visual>
  </link>
  <joint name="quill_to_flange" type="fixed">
    <parent link="quill"/>
    <child link="flange"/>
    <origin xyz="0 0 -0.19" rpy="3.141592653589793 0 0"/>
  </joint>
  <link name="flange"/>
  <joint name="flange_to_tool0" type="fixed">
    <parent link="flange"/>
    <child link="tool0"/>
    <origin xyz="0 0 0.03" rpy="0 0 0"/>
  </joint>
  <link name="tool0"/>
</robot>
