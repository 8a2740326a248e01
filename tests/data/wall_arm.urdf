<?xml version="1.0"?>
<!-- Test fixture (tests/default_path.rs): a yaw-pitch-pitch arm mounted on a wall (the world-to-base joint turns it 90 degrees about y), written as ROS description packages write arms. Its first joint turns about a horizontal axis, so the default horizontal circle can pass near that axis. -->
<robot name="wall_arm">
  <material name="grey"><color rgba="0.5 0.5 0.5 1"/></material>
  <material name="orange"><color rgba="1 0.5 0 1"/></material>
  <link name="world"/>
  <joint name="world_to_base" type="fixed">
    <parent link="world"/><child link="base_link"/>
    <origin xyz="0 0 0.8" rpy="0 1.5708 0"/>
  </joint>
  <link name="base_link">
    <inertial><origin xyz="0 0 0.05"/><mass value="5"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
  </link>
  <joint name="joint_1" type="revolute">
    <parent link="base_link"/><child link="link_1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="100" velocity="2.0"/>
    <dynamics damping="0.1" friction="0.0"/>
    <safety_controller soft_lower_limit="-2.9" soft_upper_limit="2.9" k_position="100" k_velocity="10"/>
    <calibration rising="0.0"/>
  </joint>
  <link name="link_1">
    <inertial><origin xyz="0 0 0.05"/><mass value="2"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.005"/></inertial>
  </link>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/><child link="link_2"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.5" upper="1.5" effort="80" velocity="2.0"/>
    <dynamics damping="0.1"/>
  </joint>
  <link name="link_2">
    <inertial><origin xyz="0 0 0.15"/><mass value="1.5"/>
      <inertia ixx="0.012" ixy="0" ixz="0" iyy="0.012" iyz="0" izz="0.002"/></inertial>
  </link>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/><child link="link_3"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.2" upper="2.5" effort="40" velocity="2.0"/>
    <dynamics damping="0.05"/>
  </joint>
  <link name="link_3">
    <inertial><origin xyz="0.12 0 0"/><mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.005"/></inertial>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="link_3"/><child link="tool0"/>
    <origin xyz="0.25 0 0" rpy="0 1.5708 0"/>
  </joint>
  <link name="tool0"/>
  <transmission name="trans_1">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_1"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor_1"><mechanicalReduction>100</mechanicalReduction></actuator>
  </transmission>
  <gazebo reference="link_1"><material>Gazebo/Orange</material></gazebo>
  <gazebo><plugin name="gazebo_ros_control" filename="libgazebo_ros_control.so"><robotNamespace>/</robotNamespace></plugin></gazebo>
</robot>
