<?xml version="1.0"?>
<!-- A vendor-style 2R horizontal arm, written the way manufacturers' description
     packages write them rather than the way a textbook would:
     * a "world" link with a fixed joint to the base, and a fixed pedestal/column
       between the base and the first moving joint (three fixed joints before it);
     * inertial frames rotated against the link frames (rpy on every inertial
       origin), with products of inertia, and a fixed flange and tool frame with
       their own small masses after the last joint;
     * mesh visuals (package:// paths; the simulator reads only the dynamics);
     * limits and efforts as in a datasheet.
     Kinematics: vertical joint axes, l1 = 0.35 m, l2 = 0.25 m + a 0.05 m flange
     and tool, reach 0.65 m. No joint damping in the URDF. -->
<robot name="vendor_arm">
  <link name="world"/>
  <joint name="world_to_base" type="fixed">
    <parent link="world"/>
    <child link="base_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="base_link">
    <visual>
      <geometry><mesh filename="package://vendor_arm_description/meshes/base.stl"/></geometry>
    </visual>
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="12"/>
      <inertia ixx="0.2" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.1"/>
    </inertial>
  </link>
  <joint name="base_to_column" type="fixed">
    <parent link="base_link"/>
    <child link="column"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
  </joint>
  <link name="column">
    <visual>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <geometry><mesh filename="package://vendor_arm_description/meshes/column.dae" scale="0.001 0.001 0.001"/></geometry>
    </visual>
    <inertial>
      <origin xyz="0 0 0.15" rpy="0 0 0.7853981633974483"/>
      <mass value="6"/>
      <inertia ixx="0.06" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="joint_1" type="revolute">
    <parent link="column"/>
    <child link="arm_1"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="80" velocity="4"/>
  </joint>
  <link name="arm_1">
    <visual>
      <geometry><mesh filename="package://vendor_arm_description/meshes/arm_1.stl"/></geometry>
    </visual>
    <inertial>
      <!-- principal axes: turned 0.3 rad about z, tilted 0.05 rad about y -->
      <origin xyz="0.16 0.005 0.02" rpy="0 0.05 0.3"/>
      <mass value="4.2"/>
      <inertia ixx="0.007" ixy="0.0004" ixz="0" iyy="0.052" iyz="0" izz="0.055"/>
    </inertial>
  </link>
  <joint name="joint_2" type="revolute">
    <parent link="arm_1"/>
    <child link="arm_2"/>
    <origin xyz="0.35 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="40" velocity="6"/>
  </joint>
  <link name="arm_2">
    <visual>
      <geometry><mesh filename="package://vendor_arm_description/meshes/arm_2.stl"/></geometry>
    </visual>
    <inertial>
      <!-- principal frame turned 90° about z and tilted 0.08 rad about x -->
      <origin xyz="0.11 -0.004 0.01" rpy="0.08 0 1.5707963267948966"/>
      <mass value="1.8"/>
      <inertia ixx="0.014" ixy="0" ixz="0.0002" iyy="0.0015" iyz="0" izz="0.0145"/>
    </inertial>
  </link>
  <joint name="arm_2_to_flange" type="fixed">
    <parent link="arm_2"/>
    <child link="flange"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
  </joint>
  <link name="flange">
    <visual>
      <geometry><mesh filename="package://vendor_arm_description/meshes/flange.stl"/></geometry>
    </visual>
    <inertial>
      <origin xyz="0.02 0 0" rpy="0 1.5707963267948966 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0001"/>
    </inertial>
  </link>
  <joint name="flange_to_tool" type="fixed">
    <parent link="flange"/>
    <child link="tool0"/>
    <origin xyz="0.05 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool0"/>
</robot>
