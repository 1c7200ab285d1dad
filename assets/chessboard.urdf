<?xml version="1.0"?>
<robot name="chessboard">
  <link name="board">
    <inertial><mass value="0.000000"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual>
      <origin xyz="0.000000 0.000000 0.000000" rpy="0.000000 0.000000 0.000000"/>
      <geometry><mesh filename="chessboard.obj" scale="1.000000 1.000000 1.000000"/></geometry>
    </visual>
  </link>
</robot>
