<?xml version="1.0"?>
<!--
  The planar 5-link, 7-coordinate biped of Martinez-Fonseca et al. (ISA Trans. 2016), section 2.
  q = [x0, y0, alpha, beta_L, beta_R, gamma_L, gamma_R]:
    x0, y0   torso centre-of-mass position; the paper's vertical y is the world z axis here,
    alpha    torso angle to the vertical, positive leaning forward (+x),
    beta_*   thigh-to-torso angle, positive = hip flexion (knee moves forward),
    gamma_*  knee angle between thigh and shank, positive = knee flexion (foot moves back).
  Lengths l0/l1/l2 = 0.8/0.5/0.5 m, masses 5/2/1 kg, centres of mass at half length,
  inertias m*l^2/12 about the pitch axis (y). The torso centre of mass is r0 = l0/2 above the hips.
  The <biped_adrc> element (ignored by URDF parsers) declares the coordinate order and roles.
-->
<robot name="planar_biped">
  <biped_adrc coordinates="x0 y0 alpha beta_L beta_R gamma_L gamma_R"
              base="x0 y0 alpha" joints="beta_L beta_R gamma_L gamma_R" tips="tip_L tip_R"/>
  <link name="world"/>
  <joint name="x0" type="prismatic">
    <parent link="world"/><child link="base_x"/><axis xyz="1 0 0"/><limit lower="-1e3" upper="1e3" effort="1e3" velocity="1e3"/>
  </joint>
  <link name="base_x"/>
  <joint name="y0" type="prismatic">
    <parent link="base_x"/><child link="base_xz"/><axis xyz="0 0 1"/><limit lower="-1e3" upper="1e3" effort="1e3" velocity="1e3"/>
  </joint>
  <link name="base_xz"/>
  <joint name="alpha" type="revolute">
    <parent link="base_xz"/><child link="torso"/><axis xyz="0 1 0"/><limit lower="-3.1416" upper="3.1416" effort="200" velocity="30"/>
  </joint>
  <link name="torso">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="0.2666666667" iyy="0.2666666667" izz="1e-06" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0"/>
      <geometry><box size="0.08 0.08 0.8"/></geometry>
      <material name="torso_grey"><color rgba="0.55 0.6 0.7 1"/></material>
    </visual>
  </link>
  <joint name="beta_L" type="revolute">
    <parent link="torso"/><child link="thigh_L"/>
    <origin xyz="0 0.06 -0.4"/><axis xyz="0 -1 0"/><limit lower="-3.1416" upper="3.1416" effort="200" velocity="30"/>
  </joint>
  <link name="thigh_L">
    <inertial>
      <origin xyz="0 0 -0.25"/>
      <mass value="2"/>
      <inertia ixx="0.04166666667" iyy="0.04166666667" izz="1e-06" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.25"/>
      <geometry><box size="0.05 0.05 0.5"/></geometry>
      <material name="thigh_L"><color rgba="0.2 0.45 0.85 1"/></material>
    </visual>
  </link>
  <joint name="gamma_L" type="revolute">
    <parent link="thigh_L"/><child link="shank_L"/>
    <origin xyz="0 0 -0.5"/><axis xyz="0 1 0"/><limit lower="-3.1416" upper="3.1416" effort="200" velocity="30"/>
  </joint>
  <link name="shank_L">
    <inertial>
      <origin xyz="0 0 -0.25"/>
      <mass value="1"/>
      <inertia ixx="0.02083333333" iyy="0.02083333333" izz="1e-06" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.25"/>
      <geometry><box size="0.04 0.04 0.5"/></geometry>
      <material name="shank_L"><color rgba="0.2 0.45 0.85 1"/></material>
    </visual>
  </link>
  <joint name="tip_L_joint" type="fixed">
    <parent link="shank_L"/><child link="tip_L"/><origin xyz="0 0 -0.5"/>
  </joint>
  <link name="tip_L"/>
  <joint name="beta_R" type="revolute">
    <parent link="torso"/><child link="thigh_R"/>
    <origin xyz="0 -0.06 -0.4"/><axis xyz="0 -1 0"/><limit lower="-3.1416" upper="3.1416" effort="200" velocity="30"/>
  </joint>
  <link name="thigh_R">
    <inertial>
      <origin xyz="0 0 -0.25"/>
      <mass value="2"/>
      <inertia ixx="0.04166666667" iyy="0.04166666667" izz="1e-06" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.25"/>
      <geometry><box size="0.05 0.05 0.5"/></geometry>
      <material name="thigh_R"><color rgba="0.85 0.35 0.2 1"/></material>
    </visual>
  </link>
  <joint name="gamma_R" type="revolute">
    <parent link="thigh_R"/><child link="shank_R"/>
    <origin xyz="0 0 -0.5"/><axis xyz="0 1 0"/><limit lower="-3.1416" upper="3.1416" effort="200" velocity="30"/>
  </joint>
  <link name="shank_R">
    <inertial>
      <origin xyz="0 0 -0.25"/>
      <mass value="1"/>
      <inertia ixx="0.02083333333" iyy="0.02083333333" izz="1e-06" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.25"/>
      <geometry><box size="0.04 0.04 0.5"/></geometry>
      <material name="shank_R"><color rgba="0.85 0.35 0.2 1"/></material>
    </visual>
  </link>
  <joint name="tip_R_joint" type="fixed">
    <parent link="shank_R"/><child link="tip_R"/><origin xyz="0 0 -0.5"/>
  </joint>
  <link name="tip_R"/>
</robot>
