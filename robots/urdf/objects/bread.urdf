<?xml version="1.0"?>
<!-- hri_demo kitchen object "bread": a simple box, box collision shape (see PITFALLS: boxes grasp best). Units: metres, kilograms. -->
<robot name="bread">
  <link name="bread">
    <contact><lateral_friction value="1.0"/><spinning_friction value="0.002"/></contact>
    <inertial><origin xyz="0 0 0"/><mass value="0.05"/><inertia ixx="1.510e-05" iyy="1.927e-05" izz="2.104e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><box size="0.055 0.045 0.04"/></geometry><material name="bread_colour"><color rgba="0.8 0.6 0.35 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><box size="0.055 0.045 0.04"/></geometry></collision>
  </link>
</robot>
