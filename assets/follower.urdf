<?xml version="1.0"?>
<robot name="follower">
  <link name="base_link">
    <inertial><mass value="0.000000"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual>
      <origin xyz="0.000000 0.000000 0.000000" rpy="0.000000 0.000000 0.000000"/>
      <geometry><mesh filename="follower_body.obj" scale="0.200000 0.200000 0.200000"/></geometry>
    </visual>
    <visual>
      <origin xyz="0.000000 0.000000 0.220000" rpy="0.000000 0.000000 0.000000"/>
      <geometry><mesh filename="lidar_puck.obj" scale="1.000000 1.000000 1.000000"/></geometry>
    </visual>
    <visual>
      <origin xyz="-0.080000 0.000000 0.280000" rpy="0.000000 0.000000 0.000000"/>
      <geometry><mesh filename="mast.obj" scale="1.000000 1.000000 1.220000"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.000000 0.000000 0.150000" rpy="0.000000 0.000000 0.000000"/>
      <geometry><cylinder radius="0.200000" length="0.300000"/></geometry>
    </collision>
  </link>
  <link name="camera_link">
    <inertial><mass value="0.000000"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual>
      <origin xyz="0.000000 0.000000 0.000000" rpy="0.000000 0.000000 0.000000"/>
      <geometry><mesh filename="camera_head.obj" scale="1.000000 1.000000 1.000000"/></geometry>
    </visual>
    <visual>
      <origin xyz="-0.020000 0.000000 -0.400000" rpy="0.000000 0.000000 0.000000"/>
      <geometry><mesh filename="camera_post.obj" scale="1.000000 1.000000 0.370000"/></geometry>
    </visual>
  </link>
  <joint name="pan_joint" type="revolute">
    <parent link="base_link"/>
    <child link="camera_link"/>
    <origin xyz="0.050000 0.000000 0.600000" rpy="0.000000 0.000000 0.000000"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141593" upper="3.141593" effort="1.000000" velocity="10.000000"/>
  </joint>
  <link name="lidar_link">
    <inertial><mass value="0.000000"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
  </link>
  <joint name="lidar_joint" type="fixed">
    <parent link="base_link"/>
    <child link="lidar_link"/>
    <origin xyz="0.000000 0.000000 0.250000" rpy="0.000000 0.000000 0.000000"/>
  </joint>
</robot>
