<?xml version="1.0"?>
<robot name="sdh">
  <link name="palm">
    <inertial><origin xyz="0 0 -0.04500" rpy="0 0 0"/><mass value="1.2"/><inertia ixx="0.00012" iyy="0.00012" izz="0.00012" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.04500" rpy="0 0 0"/><geometry><cylinder radius="0.04800" length="0.09000"/></geometry></visual>
    <collision><origin xyz="0 0 -0.04500" rpy="0 0 0"/><geometry><cylinder radius="0.04800" length="0.09000"/></geometry></collision>
  </link>
  <link name="finger1_base">
    <inertial><origin xyz="0 0 0.005" rpy="0 0 0"/><mass value="0.05"/><inertia ixx="5e-06" iyy="5e-06" izz="5e-06" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.005" rpy="0 0 0"/><geometry><box size="0.02000 0.02000 0.01000"/></geometry></visual>
    <collision><origin xyz="0 0 0.005" rpy="0 0 0"/><geometry><box size="0.02000 0.02000 0.01000"/></geometry></collision>
  </link>
  <joint name="finger1_rotation" type="revolute">
    <parent link="palm"/><child link="finger1_base"/>
    <origin xyz="0.01884 0.03300 0" rpy="0 0 3.141593"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.000000" upper="1.570796" effort="1.4" velocity="1.0"/>
  </joint>
  <link name="finger1_proximal_link">
    <inertial><origin xyz="0 0 0.04325" rpy="0 0 0"/><mass value="0.08"/><inertia ixx="8e-06" iyy="8e-06" izz="8e-06" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.04325" rpy="0 0 0"/><geometry><box size="0.02000 0.02200 0.08650"/></geometry></visual>
    <collision><origin xyz="0 0 0.04325" rpy="0 0 0"/><geometry><box size="0.02000 0.02200 0.08650"/></geometry></collision>
  </link>
  <joint name="finger1_proximal" type="revolute">
    <parent link="finger1_base"/><child link="finger1_proximal_link"/>
    <origin xyz="0 0 0.01000" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.570796" upper="1.570796" effort="1.4" velocity="1.0"/>
  </joint>
  <link name="finger1_distal_link">
    <inertial><origin xyz="0 0 0.03425" rpy="0 0 0"/><mass value="0.08"/><inertia ixx="8e-06" iyy="8e-06" izz="8e-06" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.03425" rpy="0 0 0"/><geometry><box size="0.02000 0.02200 0.06850"/></geometry></visual>
    <collision><origin xyz="0 0 0.03425" rpy="0 0 0"/><geometry><box size="0.02000 0.02200 0.06850"/></geometry></collision>
  </link>
  <joint name="finger1_distal" type="revolute">
    <parent link="finger1_proximal_link"/><child link="finger1_distal_link"/>
    <origin xyz="0 0 0.08650" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.570796" upper="1.570796" effort="1.4" velocity="1.0"/>
  </joint>
  <link name="finger2_base">
    <inertial><origin xyz="0 0 0.005" rpy="0 0 0"/><mass value="0.05"/><inertia ixx="5e-06" iyy="5e-06" izz="5e-06" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.005" rpy="0 0 0"/><geometry><box size="0.02000 0.02000 0.01000"/></geometry></visual>
    <collision><origin xyz="0 0 0.005" rpy="0 0 0"/><geometry><box size="0.02000 0.02000 0.01000"/></geometry></collision>
  </link>
  <joint name="finger2_mount" type="fixed">
    <parent link="palm"/><child link="finger2_base"/>
    <origin xyz="-0.03800 0.00000 0" rpy="0 0 0.000000"/>
  </joint>
  <link name="finger2_proximal_link">
    <inertial><origin xyz="0 0 0.04325" rpy="0 0 0"/><mass value="0.08"/><inertia ixx="8e-06" iyy="8e-06" izz="8e-06" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.04325" rpy="0 0 0"/><geometry><box size="0.02000 0.02200 0.08650"/></geometry></visual>
    <collision><origin xyz="0 0 0.04325" rpy="0 0 0"/><geometry><box size="0.02000 0.02200 0.08650"/></geometry></collision>
  </link>
  <joint name="finger2_proximal" type="revolute">
    <parent link="finger2_base"/><child link="finger2_proximal_link"/>
    <origin xyz="0 0 0.01000" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.570796" upper="1.570796" effort="1.4" velocity="1.0"/>
  </joint>
  <link name="finger2_distal_link">
    <inertial><origin xyz="0 0 0.03425" rpy="0 0 0"/><mass value="0.08"/><inertia ixx="8e-06" iyy="8e-06" izz="8e-06" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.03425" rpy="0 0 0"/><geometry><box size="0.02000 0.02200 0.06850"/></geometry></visual>
    <collision><origin xyz="0 0 0.03425" rpy="0 0 0"/><geometry><box size="0.02000 0.02200 0.06850"/></geometry></collision>
  </link>
  <joint name="finger2_distal" type="revolute">
    <parent link="finger2_proximal_link"/><child link="finger2_distal_link"/>
    <origin xyz="0 0 0.08650" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.570796" upper="1.570796" effort="1.4" velocity="1.0"/>
  </joint>
  <link name="finger3_base">
    <inertial><origin xyz="0 0 0.005" rpy="0 0 0"/><mass value="0.05"/><inertia ixx="5e-06" iyy="5e-06" izz="5e-06" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.005" rpy="0 0 0"/><geometry><box size="0.02000 0.02000 0.01000"/></geometry></visual>
    <collision><origin xyz="0 0 0.005" rpy="0 0 0"/><geometry><box size="0.02000 0.02000 0.01000"/></geometry></collision>
  </link>
  <joint name="finger3_rotation" type="revolute">
    <parent link="palm"/><child link="finger3_base"/>
    <origin xyz="0.01884 -0.03300 0" rpy="0 0 3.141593"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0.000000" upper="1.570796" effort="1.4" velocity="1.0"/>
  </joint>
  <link name="finger3_proximal_link">
    <inertial><origin xyz="0 0 0.04325" rpy="0 0 0"/><mass value="0.08"/><inertia ixx="8e-06" iyy="8e-06" izz="8e-06" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.04325" rpy="0 0 0"/><geometry><box size="0.02000 0.02200 0.08650"/></geometry></visual>
    <collision><origin xyz="0 0 0.04325" rpy="0 0 0"/><geometry><box size="0.02000 0.02200 0.08650"/></geometry></collision>
  </link>
  <joint name="finger3_proximal" type="revolute">
    <parent link="finger3_base"/><child link="finger3_proximal_link"/>
    <origin xyz="0 0 0.01000" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.570796" upper="1.570796" effort="1.4" velocity="1.0"/>
  </joint>
  <link name="finger3_distal_link">
    <inertial><origin xyz="0 0 0.03425" rpy="0 0 0"/><mass value="0.08"/><inertia ixx="8e-06" iyy="8e-06" izz="8e-06" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.03425" rpy="0 0 0"/><geometry><box size="0.02000 0.02200 0.06850"/></geometry></visual>
    <collision><origin xyz="0 0 0.03425" rpy="0 0 0"/><geometry><box size="0.02000 0.02200 0.06850"/></geometry></collision>
  </link>
  <joint name="finger3_distal" type="revolute">
    <parent link="finger3_proximal_link"/><child link="finger3_distal_link"/>
    <origin xyz="0 0 0.08650" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.570796" upper="1.570796" effort="1.4" velocity="1.0"/>
  </joint>
</robot>
