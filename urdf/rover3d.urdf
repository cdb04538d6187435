<?xml version="1.0"?>
<!-- Made by 'rocker-bogie urdf' (model spatial) from config/rover3d.yaml: do not edit. -->
<robot name="rocker_bogie">
  <material name="grey"><color rgba="0.75 0.75 0.72 1"/></material>
  <material name="dark"><color rgba="0.25 0.27 0.3 1"/></material>
  <material name="black"><color rgba="0.08 0.08 0.08 1"/></material>
  <material name="orange"><color rgba="0.95 0.55 0.1 1"/></material>
  <link name="base_link"/>
  <link name="body">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="17.5"/>
      <inertia ixx="0.3245" ixy="0" ixz="0" iyy="0.616" iyz="0" izz="0.7583"/>
    </inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.6 0.36 0.25"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.6 0.36 0.25"/></geometry></collision>
  </link>
  <link name="rocker_left">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.035" iyz="0" izz="0"/>
    </inertial>
    <visual><origin xyz="-0.172 0 -0.1145" rpy="0 2.55426119 0"/><geometry><box size="0.413251739 0.03 0.03"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="-0.172 0 -0.1145" rpy="0 2.55426119 0"/><geometry><box size="0.413251739 0.03 0.03"/></geometry></collision>
    <visual><origin xyz="0.08725 0 -0.0745" rpy="0 0.706735468 0"/><geometry><box size="0.229458602 0.03 0.03"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.08725 0 -0.0745" rpy="0 0.706735468 0"/><geometry><box size="0.229458602 0.03 0.03"/></geometry></collision>
  </link>
  <link name="bogie_left">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0"/>
    </inertial>
    <visual><origin xyz="0.06475 0 -0.04" rpy="0 0.553376522 0"/><geometry><box size="0.152217772 0.03 0.03"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.06475 0 -0.04" rpy="0 0.553376522 0"/><geometry><box size="0.152217772 0.03 0.03"/></geometry></collision>
    <visual><origin xyz="-0.06475 0 -0.04" rpy="0 2.58821613 0"/><geometry><box size="0.152217772 0.03 0.03"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="-0.06475 0 -0.04" rpy="0 2.58821613 0"/><geometry><box size="0.152217772 0.03 0.03"/></geometry></collision>
  </link>
  <link name="upright_front_left">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0.004"/>
    </inertial>
    <visual><origin xyz="0 0 0.06" rpy="0 0 0"/><geometry><box size="0.03 0.03 0.12"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0.06" rpy="0 0 0"/><geometry><box size="0.03 0.03 0.12"/></geometry></collision>
  </link>
  <link name="wheel_front_left">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0"/>
    </inertial>
    <visual><origin xyz="0 0 0" rpy="1.57079633 0 0"/><geometry><cylinder radius="0.1" length="0.08"/></geometry><material name="black"/></visual>
    <collision><origin xyz="0 0 0" rpy="1.57079633 0 0"/><geometry><cylinder radius="0.1" length="0.08"/></geometry></collision>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.16 0.084 0.02"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.16 0.084 0.02"/></geometry></collision>
  </link>
  <link name="wheel_middle_left">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0"/>
    </inertial>
    <visual><origin xyz="0 0 0" rpy="1.57079633 0 0"/><geometry><cylinder radius="0.1" length="0.08"/></geometry><material name="black"/></visual>
    <collision><origin xyz="0 0 0" rpy="1.57079633 0 0"/><geometry><cylinder radius="0.1" length="0.08"/></geometry></collision>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.16 0.084 0.02"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.16 0.084 0.02"/></geometry></collision>
  </link>
  <link name="upright_rear_left">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0.004"/>
    </inertial>
    <visual><origin xyz="0 0 0.06" rpy="0 0 0"/><geometry><box size="0.03 0.03 0.12"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0.06" rpy="0 0 0"/><geometry><box size="0.03 0.03 0.12"/></geometry></collision>
  </link>
  <link name="wheel_rear_left">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0"/>
    </inertial>
    <visual><origin xyz="0 0 0" rpy="1.57079633 0 0"/><geometry><cylinder radius="0.1" length="0.08"/></geometry><material name="black"/></visual>
    <collision><origin xyz="0 0 0" rpy="1.57079633 0 0"/><geometry><cylinder radius="0.1" length="0.08"/></geometry></collision>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.16 0.084 0.02"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.16 0.084 0.02"/></geometry></collision>
  </link>
  <link name="rocker_right">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.035" iyz="0" izz="0"/>
    </inertial>
    <visual><origin xyz="-0.172 0 -0.1145" rpy="0 2.55426119 0"/><geometry><box size="0.413251739 0.03 0.03"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="-0.172 0 -0.1145" rpy="0 2.55426119 0"/><geometry><box size="0.413251739 0.03 0.03"/></geometry></collision>
    <visual><origin xyz="0.08725 0 -0.0745" rpy="0 0.706735468 0"/><geometry><box size="0.229458602 0.03 0.03"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.08725 0 -0.0745" rpy="0 0.706735468 0"/><geometry><box size="0.229458602 0.03 0.03"/></geometry></collision>
  </link>
  <link name="bogie_right">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0"/>
    </inertial>
    <visual><origin xyz="0.06475 0 -0.04" rpy="0 0.553376522 0"/><geometry><box size="0.152217772 0.03 0.03"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.06475 0 -0.04" rpy="0 0.553376522 0"/><geometry><box size="0.152217772 0.03 0.03"/></geometry></collision>
    <visual><origin xyz="-0.06475 0 -0.04" rpy="0 2.58821613 0"/><geometry><box size="0.152217772 0.03 0.03"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="-0.06475 0 -0.04" rpy="0 2.58821613 0"/><geometry><box size="0.152217772 0.03 0.03"/></geometry></collision>
  </link>
  <link name="upright_front_right">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0.004"/>
    </inertial>
    <visual><origin xyz="0 0 0.06" rpy="0 0 0"/><geometry><box size="0.03 0.03 0.12"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0.06" rpy="0 0 0"/><geometry><box size="0.03 0.03 0.12"/></geometry></collision>
  </link>
  <link name="wheel_front_right">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0"/>
    </inertial>
    <visual><origin xyz="0 0 0" rpy="1.57079633 0 0"/><geometry><cylinder radius="0.1" length="0.08"/></geometry><material name="black"/></visual>
    <collision><origin xyz="0 0 0" rpy="1.57079633 0 0"/><geometry><cylinder radius="0.1" length="0.08"/></geometry></collision>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.16 0.084 0.02"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.16 0.084 0.02"/></geometry></collision>
  </link>
  <link name="wheel_middle_right">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0"/>
    </inertial>
    <visual><origin xyz="0 0 0" rpy="1.57079633 0 0"/><geometry><cylinder radius="0.1" length="0.08"/></geometry><material name="black"/></visual>
    <collision><origin xyz="0 0 0" rpy="1.57079633 0 0"/><geometry><cylinder radius="0.1" length="0.08"/></geometry></collision>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.16 0.084 0.02"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.16 0.084 0.02"/></geometry></collision>
  </link>
  <link name="upright_rear_right">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0.004"/>
    </inertial>
    <visual><origin xyz="0 0 0.06" rpy="0 0 0"/><geometry><box size="0.03 0.03 0.12"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0.06" rpy="0 0 0"/><geometry><box size="0.03 0.03 0.12"/></geometry></collision>
  </link>
  <link name="wheel_rear_right">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0"/>
    </inertial>
    <visual><origin xyz="0 0 0" rpy="1.57079633 0 0"/><geometry><cylinder radius="0.1" length="0.08"/></geometry><material name="black"/></visual>
    <collision><origin xyz="0 0 0" rpy="1.57079633 0 0"/><geometry><cylinder radius="0.1" length="0.08"/></geometry></collision>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.16 0.084 0.02"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.16 0.084 0.02"/></geometry></collision>
  </link>
  <joint name="base_to_body" type="fixed">
    <parent link="base_link"/>
    <child link="body"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="rocker_left" type="revolute">
    <parent link="body"/>
    <child link="rocker_left"/>
    <origin xyz="0 0.25 0.009" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.7" upper="0.7" effort="0" velocity="0"/>
  </joint>
  <joint name="bogie_left" type="revolute">
    <parent link="rocker_left"/>
    <child link="bogie_left"/>
    <origin xyz="0.1745 0 -0.149" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.9" upper="0.9" effort="0" velocity="0"/>
  </joint>
  <joint name="steer_front_left" type="revolute">
    <parent link="bogie_left"/>
    <child link="upright_front_left"/>
    <origin xyz="0.1295 0 -0.08" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5708" upper="1.5708" effort="6" velocity="2"/>
  </joint>
  <joint name="wheel_front_left" type="continuous">
    <parent link="upright_front_left"/>
    <child link="wheel_front_left"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="14.1428793" velocity="1.64963205"/>
  </joint>
  <joint name="wheel_middle_left" type="continuous">
    <parent link="bogie_left"/>
    <child link="wheel_middle_left"/>
    <origin xyz="-0.1295 0 -0.08" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="14.1428793" velocity="1.64963205"/>
  </joint>
  <joint name="steer_rear_left" type="revolute">
    <parent link="rocker_left"/>
    <child link="upright_rear_left"/>
    <origin xyz="-0.344 0 -0.229" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5708" upper="1.5708" effort="6" velocity="2"/>
  </joint>
  <joint name="wheel_rear_left" type="continuous">
    <parent link="upright_rear_left"/>
    <child link="wheel_rear_left"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="14.1428793" velocity="1.64963205"/>
  </joint>
  <joint name="rocker_right" type="revolute">
    <parent link="body"/>
    <child link="rocker_right"/>
    <origin xyz="0 -0.25 0.009" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.7" upper="0.7" effort="0" velocity="0"/>
  </joint>
  <joint name="bogie_right" type="revolute">
    <parent link="rocker_right"/>
    <child link="bogie_right"/>
    <origin xyz="0.1745 0 -0.149" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.9" upper="0.9" effort="0" velocity="0"/>
  </joint>
  <joint name="steer_front_right" type="revolute">
    <parent link="bogie_right"/>
    <child link="upright_front_right"/>
    <origin xyz="0.1295 0 -0.08" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5708" upper="1.5708" effort="6" velocity="2"/>
  </joint>
  <joint name="wheel_front_right" type="continuous">
    <parent link="upright_front_right"/>
    <child link="wheel_front_right"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="14.1428793" velocity="1.64963205"/>
  </joint>
  <joint name="wheel_middle_right" type="continuous">
    <parent link="bogie_right"/>
    <child link="wheel_middle_right"/>
    <origin xyz="-0.1295 0 -0.08" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="14.1428793" velocity="1.64963205"/>
  </joint>
  <joint name="steer_rear_right" type="revolute">
    <parent link="rocker_right"/>
    <child link="upright_rear_right"/>
    <origin xyz="-0.344 0 -0.229" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5708" upper="1.5708" effort="6" velocity="2"/>
  </joint>
  <joint name="wheel_rear_right" type="continuous">
    <parent link="upright_rear_right"/>
    <child link="wheel_rear_right"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="14.1428793" velocity="1.64963205"/>
  </joint>
</robot>
