<?xml version="1.0"?>
<robot name="mecanum6">
  <link name="base">
    <inertial>
      <origin xyz="0.0 0.0 0.1" rpy="0.0 0.0 0.0"/>
      <mass value="40.0"/>
      <inertia ixx="0.6666666666666669" ixy="0.0" ixz="0.0" iyy="1.3333333333333333" iyz="0.0" izz="1.7333333333333334"/>
    </inertial>
  </link>
  <joint name="wheel_fl_joint" type="continuous">
    <parent link="base"/>
    <child link="wheel_fl"/>
    <origin xyz="0.22 0.19 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit effort="100.0" velocity="20.0"/>
  </joint>
  <link name="wheel_fl">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0007583333333333335" ixy="0.0" ixz="0.0" iyy="0.0012500000000000002" iyz="0.0" izz="0.0007583333333333335"/>
    </inertial>
  </link>
  <joint name="wheel_fr_joint" type="continuous">
    <parent link="base"/>
    <child link="wheel_fr"/>
    <origin xyz="0.22 -0.19 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit effort="100.0" velocity="20.0"/>
  </joint>
  <link name="wheel_fr">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0007583333333333335" ixy="0.0" ixz="0.0" iyy="0.0012500000000000002" iyz="0.0" izz="0.0007583333333333335"/>
    </inertial>
  </link>
  <joint name="wheel_rl_joint" type="continuous">
    <parent link="base"/>
    <child link="wheel_rl"/>
    <origin xyz="-0.22 0.19 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit effort="100.0" velocity="20.0"/>
  </joint>
  <link name="wheel_rl">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0007583333333333335" ixy="0.0" ixz="0.0" iyy="0.0012500000000000002" iyz="0.0" izz="0.0007583333333333335"/>
    </inertial>
  </link>
  <joint name="wheel_rr_joint" type="continuous">
    <parent link="base"/>
    <child link="wheel_rr"/>
    <origin xyz="-0.22 -0.19 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit effort="100.0" velocity="20.0"/>
  </joint>
  <link name="wheel_rr">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0007583333333333335" ixy="0.0" ixz="0.0" iyy="0.0012500000000000002" iyz="0.0" izz="0.0007583333333333335"/>
    </inertial>
  </link>
  <joint name="arm_mount" type="fixed">
    <parent link="base"/>
    <child link="arm_base"/>
    <origin xyz="0.15 0.0 0.2" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="arm_base"/>
  <joint name="joint_1" type="revolute">
    <parent link="arm_base"/>
    <child link="link_1"/>
    <origin xyz="0.0 0.0 0.09" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-3.1416" upper="3.1416" effort="100.0" velocity="2.0"/>
  </joint>
  <link name="link_1">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="3.7"/>
      <inertia ixx="0.00888" ixy="0.0" ixz="0.0" iyy="0.00888" iyz="0.0" izz="0.00888"/>
    </inertial>
  </link>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0.0 0.13 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-3.1416" upper="3.1416" effort="100.0" velocity="2.0"/>
  </joint>
  <link name="link_2">
    <inertial>
      <origin xyz="0.0 0.0 0.2125" rpy="0.0 0.0 0.0"/>
      <mass value="8.4"/>
      <inertia ixx="0.13343750000000001" ixy="0.0" ixz="0.0" iyy="0.13343750000000001" iyz="0.0" izz="0.014000000000000004"/>
    </inertial>
  </link>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0.0 -0.12 0.425" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-3.1416" upper="3.1416" effort="100.0" velocity="2.5"/>
  </joint>
  <link name="link_3">
    <inertial>
      <origin xyz="0.0 0.0 0.195" rpy="0.0 0.0 0.0"/>
      <mass value="2.3"/>
      <inertia ixx="0.030379166666666665" ixy="0.0" ixz="0.0" iyy="0.030379166666666665" iyz="0.0" izz="0.002453333333333333"/>
    </inertial>
  </link>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="0.0 0.0 0.39" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-3.1416" upper="3.1416" effort="100.0" velocity="3.0"/>
  </joint>
  <link name="link_4">
    <inertial>
      <origin xyz="0.0 0.09 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="1.2"/>
      <inertia ixx="0.0009800000000000002" ixy="0.0" ixz="0.0" iyy="0.0009800000000000002" iyz="0.0" izz="0.0009800000000000002"/>
    </inertial>
  </link>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="0.0 0.09 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-3.1416" upper="3.1416" effort="100.0" velocity="3.0"/>
  </joint>
  <link name="link_5">
    <inertial>
      <origin xyz="0.0 0.0 0.09" rpy="0.0 0.0 0.0"/>
      <mass value="1.2"/>
      <inertia ixx="0.0009800000000000002" ixy="0.0" ixz="0.0" iyy="0.0009800000000000002" iyz="0.0" izz="0.0009800000000000002"/>
    </inertial>
  </link>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="0.0 0.0 0.09" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-3.1416" upper="3.1416" effort="100.0" velocity="3.0"/>
  </joint>
  <link name="link_6">
    <inertial>
      <origin xyz="0.0 0.04 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="0.25"/>
      <inertia ixx="0.00010833333333333333" ixy="0.0" ixz="0.0" iyy="0.00010833333333333333" iyz="0.0" izz="0.00015"/>
    </inertial>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="link_6"/>
    <child link="tool"/>
    <origin xyz="0.0 0.12 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="tool"/>
</robot>
