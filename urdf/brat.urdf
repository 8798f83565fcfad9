<?xml version="1.0"?>
<!--
  Lynxmotion Brat (paper section 9) as a planar sagittal model: 3 joints a leg (hip, knee,
  ankle), each an HS-422 servo converted to a plain DC motor (framework/motor.py).
  Published: total height 8.5 in (0.216 m), width 6.0 in, 22.2 oz (0.629 kg) without
  batteries, ground clearance 2.5 in, +-90 degrees a joint. Our split of height and mass:
  foot 20 mm / 49 g, shank 65 mm / 70 g, thigh 65 mm / 70 g (each an HS-422 of 45.5 g with
  its bracket), hip bracket and electronics 66 mm / 251 g; links as uniform boxes.
  q = [x0, y0, alpha, hip_L, knee_L, ankle_L, hip_R, knee_R, ankle_R]; the paper's vertical y
  is world z; hip positive = flexion (knee forward), knee positive = flexion (foot back),
  ankle positive = dorsiflexion (toe up). Joint order = the board's pin order (docs/protocol.md).
-->
<robot name="brat">
  <biped_adrc coordinates="x0 y0 alpha hip_L knee_L ankle_L hip_R knee_R ankle_R"
              base="x0 y0 alpha" joints="hip_L knee_L ankle_L hip_R knee_R ankle_R" tips="sole_L sole_R"/>
  <link name="world"/>
  <joint name="x0" type="prismatic"><parent link="world"/><child link="base_x"/><axis xyz="1 0 0"/><limit lower="-1e3" upper="1e3" effort="1e3" velocity="1e3"/></joint>
  <link name="base_x"/>
  <joint name="y0" type="prismatic"><parent link="base_x"/><child link="base_xz"/><axis xyz="0 0 1"/><limit lower="-1e3" upper="1e3" effort="1e3" velocity="1e3"/></joint>
  <link name="base_xz"/>
  <joint name="alpha" type="revolute"><parent link="base_xz"/><child link="torso"/><axis xyz="0 1 0"/><limit lower="-1e3" upper="1e3" effort="1e3" velocity="1e3"/></joint>
  <link name="torso">
    <inertial><origin xyz="0 0 0.033"/><mass value="0.251"/><inertia ixx="0.000574372" iyy="0.000143405" izz="0.00053555" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.033"/><geometry><box size="0.05 0.152 0.066"/></geometry><material name="brat_black"><color rgba="0.15 0.15 0.15 1"/></material></visual>
  </link>
  <joint name="hip_L" type="revolute">
    <parent link="torso"/><child link="thigh_L"/><origin xyz="0 0.045 0"/><axis xyz="0 -1 0"/><limit lower="-1.5708" upper="1.5708" effort="0.402" velocity="6.54"/>
  </joint>
  <link name="thigh_L">
    <inertial><origin xyz="0 0 -0.0325"/><mass value="0.07"/><inertia ixx="3.39792e-05" iyy="2.82917e-05" izz="1.29792e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.0325"/><geometry><box size="0.025 0.04 0.065"/></geometry><material name="brat_alu_tL"><color rgba="0.7 0.7 0.72 1"/></material></visual>
  </link>
  <joint name="knee_L" type="revolute">
    <parent link="thigh_L"/><child link="shank_L"/><origin xyz="0 0 -0.065"/><axis xyz="0 1 0"/><limit lower="-1.5708" upper="1.5708" effort="0.402" velocity="6.54"/>
  </joint>
  <link name="shank_L">
    <inertial><origin xyz="0 0 -0.0325"/><mass value="0.07"/><inertia ixx="3.39792e-05" iyy="2.82917e-05" izz="1.29792e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.0325"/><geometry><box size="0.025 0.04 0.065"/></geometry><material name="brat_alu_sL"><color rgba="0.7 0.7 0.72 1"/></material></visual>
  </link>
  <joint name="ankle_L" type="revolute">
    <parent link="shank_L"/><child link="foot_L"/><origin xyz="0 0 -0.065"/><axis xyz="0 -1 0"/><limit lower="-1.5708" upper="1.5708" effort="0.402" velocity="6.54"/>
  </joint>
  <link name="foot_L">
    <inertial><origin xyz="0.01 0 -0.01"/><mass value="0.049"/><inertia ixx="1.63333e-05" iyy="3.47083e-05" izz="4.7775e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.01 0 -0.01"/><geometry><box size="0.09 0.06 0.02"/></geometry><material name="brat_footL"><color rgba="0.15 0.15 0.15 1"/></material></visual>
  </link>
  <joint name="sole_L_joint" type="fixed"><parent link="foot_L"/><child link="sole_L"/><origin xyz="0 0 -0.02"/></joint>
  <link name="sole_L"/>
  <joint name="hip_R" type="revolute">
    <parent link="torso"/><child link="thigh_R"/><origin xyz="0 -0.045 0"/><axis xyz="0 -1 0"/><limit lower="-1.5708" upper="1.5708" effort="0.402" velocity="6.54"/>
  </joint>
  <link name="thigh_R">
    <inertial><origin xyz="0 0 -0.0325"/><mass value="0.07"/><inertia ixx="3.39792e-05" iyy="2.82917e-05" izz="1.29792e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.0325"/><geometry><box size="0.025 0.04 0.065"/></geometry><material name="brat_alu_tR"><color rgba="0.7 0.7 0.72 1"/></material></visual>
  </link>
  <joint name="knee_R" type="revolute">
    <parent link="thigh_R"/><child link="shank_R"/><origin xyz="0 0 -0.065"/><axis xyz="0 1 0"/><limit lower="-1.5708" upper="1.5708" effort="0.402" velocity="6.54"/>
  </joint>
  <link name="shank_R">
    <inertial><origin xyz="0 0 -0.0325"/><mass value="0.07"/><inertia ixx="3.39792e-05" iyy="2.82917e-05" izz="1.29792e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.0325"/><geometry><box size="0.025 0.04 0.065"/></geometry><material name="brat_alu_sR"><color rgba="0.7 0.7 0.72 1"/></material></visual>
  </link>
  <joint name="ankle_R" type="revolute">
    <parent link="shank_R"/><child link="foot_R"/><origin xyz="0 0 -0.065"/><axis xyz="0 -1 0"/><limit lower="-1.5708" upper="1.5708" effort="0.402" velocity="6.54"/>
  </joint>
  <link name="foot_R">
    <inertial><origin xyz="0.01 0 -0.01"/><mass value="0.049"/><inertia ixx="1.63333e-05" iyy="3.47083e-05" izz="4.7775e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.01 0 -0.01"/><geometry><box size="0.09 0.06 0.02"/></geometry><material name="brat_footR"><color rgba="0.15 0.15 0.15 1"/></material></visual>
  </link>
  <joint name="sole_R_joint" type="fixed"><parent link="foot_R"/><child link="sole_R"/><origin xyz="0 0 -0.02"/></joint>
  <link name="sole_R"/>
</robot>
