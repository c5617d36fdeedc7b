<?xml version="1.0"?>
<!-- The demo plug-in's robot: a box chassis and a mast, placed kinematically by the scenario. -->
<robot name="demo_small_base">
  <material name="chassis"><color rgba="0.20 0.35 0.55 1"/></material>
  <link name="base_link">
    <inertial><origin xyz="0 0 0.15"/><mass value="10"/>
      <inertia ixx="0.2" ixy="0" ixz="0" iyy="0.3" iyz="0" izz="0.4"/></inertial>
    <visual><origin xyz="0 0 0.15"/><geometry><box size="0.40 0.30 0.20"/></geometry>
      <material name="chassis"/></visual>
    <collision><origin xyz="0 0 0.15"/><geometry><box size="0.40 0.30 0.20"/></geometry></collision>
    <visual><origin xyz="0 0 0.50"/><geometry><cylinder radius="0.02" length="0.60"/></geometry>
      <material name="chassis"/></visual>
  </link>
</robot>
