<?xml version="1.0"?>
<!-- KUKA LBR iiwa 14 R820 for footteleop (robots/iiwa14.urdf).
     Kinematics (joint origins, axes), position and velocity limits: KUKA's data sheet as
     used in Drake's iiwa14 description (link offsets 0.36 / 0.42 / 0.40 / 0.126 m,
     limits +-170/120/170/120/170/120/175 deg, 85/85/100/75/130/135/135 deg/s).
     Visuals are cylinders and spheres (no meshes); masses are nominal, inertias rough:
     footteleop uses the kinematics and limits only. Frame iiwa_link_ee is the flange. -->
<robot name="iiwa14">
  <link name="iiwa_link_0">
    <inertial><origin xyz="0 0 0.07875" rpy="0 0 0"/><mass value="5.0"/><inertia ixx="0.0141" ixy="0" ixz="0" iyy="0.0141" iyz="0" izz="0.0141"/></inertial>
    <visual><origin xyz="0 0 0.07875" rpy="0 0 0"/><geometry><cylinder radius="0.075" length="0.1575"/></geometry><material name="c0"><color rgba="0.9 0.45 0.1 1"/></material></visual>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.0788"/></geometry><material name="c0"><color rgba="0.9 0.45 0.1 1"/></material></visual>
    <collision><origin xyz="0 0 0.07875" rpy="0 0 0"/><geometry><cylinder radius="0.075" length="0.1575"/></geometry></collision>
  </link>
  <link name="iiwa_link_1">
    <inertial><origin xyz="0 0 0.10125" rpy="0 0 0"/><mass value="5.76"/><inertia ixx="0.0122" ixy="0" ixz="0" iyy="0.0122" iyz="0" izz="0.0122"/></inertial>
    <visual><origin xyz="0 0 0.10125" rpy="0 0 0"/><geometry><cylinder radius="0.065" length="0.2025"/></geometry><material name="c1"><color rgba="0.85 0.85 0.85 1"/></material></visual>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.0683"/></geometry><material name="c1"><color rgba="0.85 0.85 0.85 1"/></material></visual>
    <collision><origin xyz="0 0 0.10125" rpy="0 0 0"/><geometry><cylinder radius="0.065" length="0.2025"/></geometry></collision>
  </link>
  <joint name="iiwa_joint_1" type="revolute">
    <parent link="iiwa_link_0"/><child link="iiwa_link_1"/>
    <origin xyz="0 0 0.1575" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" effort="320" velocity="1.483530"/>
  </joint>
  <link name="iiwa_link_2">
    <inertial><origin xyz="0 0.10225 0" rpy="0 0 0"/><mass value="6.35"/><inertia ixx="0.0134" ixy="0" ixz="0" iyy="0.0134" iyz="0" izz="0.0134"/></inertial>
    <visual><origin xyz="0 0.10225 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.065" length="0.2045"/></geometry><material name="c0"><color rgba="0.9 0.45 0.1 1"/></material></visual>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.0683"/></geometry><material name="c0"><color rgba="0.9 0.45 0.1 1"/></material></visual>
    <collision><origin xyz="0 0.10225 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.065" length="0.2045"/></geometry></collision>
  </link>
  <joint name="iiwa_joint_2" type="revolute">
    <parent link="iiwa_link_1"/><child link="iiwa_link_2"/>
    <origin xyz="0 0 0.2025" rpy="1.5707963267948966 0 3.141592653589793"/><axis xyz="0 0 1"/>
    <limit lower="-2.094395" upper="2.094395" effort="320" velocity="1.483530"/>
  </joint>
  <link name="iiwa_link_3">
    <inertial><origin xyz="0 0 0.10775" rpy="0 0 0"/><mass value="3.5"/><inertia ixx="0.0063" ixy="0" ixz="0" iyy="0.0063" iyz="0" izz="0.0063"/></inertial>
    <visual><origin xyz="0 0 0.10775" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.2155"/></geometry><material name="c1"><color rgba="0.85 0.85 0.85 1"/></material></visual>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.0630"/></geometry><material name="c1"><color rgba="0.85 0.85 0.85 1"/></material></visual>
    <collision><origin xyz="0 0 0.10775" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.2155"/></geometry></collision>
  </link>
  <joint name="iiwa_joint_3" type="revolute">
    <parent link="iiwa_link_2"/><child link="iiwa_link_3"/>
    <origin xyz="0 0.2045 0" rpy="1.5707963267948966 0 3.141592653589793"/><axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" effort="176" velocity="1.745329"/>
  </joint>
  <link name="iiwa_link_4">
    <inertial><origin xyz="0 0.09225 0" rpy="0 0 0"/><mass value="3.5"/><inertia ixx="0.0063" ixy="0" ixz="0" iyy="0.0063" iyz="0" izz="0.0063"/></inertial>
    <visual><origin xyz="0 0.09225 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.06" length="0.1845"/></geometry><material name="c0"><color rgba="0.9 0.45 0.1 1"/></material></visual>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.0630"/></geometry><material name="c0"><color rgba="0.9 0.45 0.1 1"/></material></visual>
    <collision><origin xyz="0 0.09225 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.06" length="0.1845"/></geometry></collision>
  </link>
  <joint name="iiwa_joint_4" type="revolute">
    <parent link="iiwa_link_3"/><child link="iiwa_link_4"/>
    <origin xyz="0 0 0.2155" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.094395" upper="2.094395" effort="176" velocity="1.308997"/>
  </joint>
  <link name="iiwa_link_5">
    <inertial><origin xyz="0 0 0.10775" rpy="0 0 0"/><mass value="3.5"/><inertia ixx="0.0053" ixy="0" ixz="0" iyy="0.0053" iyz="0" izz="0.0053"/></inertial>
    <visual><origin xyz="0 0 0.10775" rpy="0 0 0"/><geometry><cylinder radius="0.055" length="0.2155"/></geometry><material name="c1"><color rgba="0.85 0.85 0.85 1"/></material></visual>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.0578"/></geometry><material name="c1"><color rgba="0.85 0.85 0.85 1"/></material></visual>
    <collision><origin xyz="0 0 0.10775" rpy="0 0 0"/><geometry><cylinder radius="0.055" length="0.2155"/></geometry></collision>
  </link>
  <joint name="iiwa_joint_5" type="revolute">
    <parent link="iiwa_link_4"/><child link="iiwa_link_5"/>
    <origin xyz="0 0.1845 0" rpy="-1.5707963267948966 3.141592653589793 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" effort="110" velocity="2.268928"/>
  </joint>
  <link name="iiwa_link_6">
    <inertial><origin xyz="0 0.04050 0" rpy="0 0 0"/><mass value="1.8"/><inertia ixx="0.0023" ixy="0" ixz="0" iyy="0.0023" iyz="0" izz="0.0023"/></inertial>
    <visual><origin xyz="0 0.04050 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.05" length="0.081"/></geometry><material name="c0"><color rgba="0.9 0.45 0.1 1"/></material></visual>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.0525"/></geometry><material name="c0"><color rgba="0.9 0.45 0.1 1"/></material></visual>
    <collision><origin xyz="0 0.04050 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.05" length="0.081"/></geometry></collision>
  </link>
  <joint name="iiwa_joint_6" type="revolute">
    <parent link="iiwa_link_5"/><child link="iiwa_link_6"/>
    <origin xyz="0 0 0.2155" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.094395" upper="2.094395" effort="40" velocity="2.356194"/>
  </joint>
  <link name="iiwa_link_7">
    <inertial><origin xyz="0 0 0.02250" rpy="0 0 0"/><mass value="1.2"/><inertia ixx="0.0010" ixy="0" ixz="0" iyy="0.0010" iyz="0" izz="0.0010"/></inertial>
    <visual><origin xyz="0 0 0.02250" rpy="0 0 0"/><geometry><cylinder radius="0.04" length="0.045"/></geometry><material name="c1"><color rgba="0.85 0.85 0.85 1"/></material></visual>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.0420"/></geometry><material name="c1"><color rgba="0.85 0.85 0.85 1"/></material></visual>
    <collision><origin xyz="0 0 0.02250" rpy="0 0 0"/><geometry><cylinder radius="0.04" length="0.045"/></geometry></collision>
  </link>
  <joint name="iiwa_joint_7" type="revolute">
    <parent link="iiwa_link_6"/><child link="iiwa_link_7"/>
    <origin xyz="0 0.081 0" rpy="-1.5707963267948966 3.141592653589793 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.054326" upper="3.054326" effort="40" velocity="2.356194"/>
  </joint>
  <link name="iiwa_link_ee"/>
  <joint name="iiwa_joint_ee" type="fixed">
    <parent link="iiwa_link_7"/><child link="iiwa_link_ee"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
  </joint>
</robot>
