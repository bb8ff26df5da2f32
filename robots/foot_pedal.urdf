<?xml version="1.0"?>
<!-- Simplified foot interface for display (footteleop.robot.load_pedal): a base plate, a mobile
     frame sliding in x (lateral, + = right) and y (+ = forward), turning by phi about z
     (+ = counter-clockwise seen from above), and a pedal pitching by theta about x (+ = toe up).
     Limits follow the paper's workspace: +-2 cm, +-12.5 deg, +-10 deg. Sizes are plausible, not
     the prototype's (the kinematics proper live in footteleop.device). -->
<robot name="foot_pedal">
  <material name="base_grey"><color rgba="0.35 0.35 0.38 1"/></material>
  <material name="frame_blue"><color rgba="0.2 0.4 0.8 1"/></material>
  <material name="pedal_black"><color rgba="0.1 0.1 0.1 1"/></material>

  <link name="base_plate">
    <visual><origin xyz="0 0 0.01"/><geometry><box size="0.40 0.45 0.02"/></geometry><material name="base_grey"/></visual>
  </link>
  <link name="slide_x"/>
  <link name="slide_y"/>
  <link name="mobile_frame">
    <visual><origin xyz="0 0 0.03"/><geometry><box size="0.20 0.34 0.02"/></geometry><material name="frame_blue"/></visual>
  </link>
  <link name="pedal">
    <visual><origin xyz="0 0.02 0.0075"/><geometry><box size="0.12 0.30 0.015"/></geometry><material name="pedal_black"/></visual>
  </link>

  <joint name="x" type="prismatic">
    <parent link="base_plate"/><child link="slide_x"/><axis xyz="1 0 0"/>
    <limit lower="-0.02" upper="0.02" effort="100" velocity="0.5"/>
  </joint>
  <joint name="y" type="prismatic">
    <parent link="slide_x"/><child link="slide_y"/><axis xyz="0 1 0"/>
    <limit lower="-0.02" upper="0.02" effort="100" velocity="0.5"/>
  </joint>
  <joint name="phi" type="revolute">
    <parent link="slide_y"/><child link="mobile_frame"/><axis xyz="0 0 1"/>
    <limit lower="-0.2182" upper="0.2182" effort="100" velocity="3.0"/>
  </joint>
  <joint name="theta" type="revolute">
    <origin xyz="0 0 0.06"/>
    <parent link="mobile_frame"/><child link="pedal"/><axis xyz="1 0 0"/>
    <limit lower="-0.1745" upper="0.1745" effort="100" velocity="3.0"/>
  </joint>
</robot>
