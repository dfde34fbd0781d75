<?xml version="1.0"?>
<!-- hri_demo kitchen object "bowl": a simple cylinder, box collision shape (see PITFALLS: boxes grasp best). Units: metres, kilograms. -->
<robot name="bowl">
  <link name="bowl">
    <contact><lateral_friction value="1.0"/><spinning_friction value="0.002"/></contact>
    <inertial><origin xyz="0 0 0"/><mass value="0.058"/><inertia ixx="2.513e-05" iyy="2.513e-05" izz="3.480e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><cylinder radius="0.03" length="0.04"/></geometry><material name="bowl_colour"><color rgba="1.0 0.55 0.1 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><box size="0.06 0.06 0.04"/></geometry></collision>
  </link>
</robot>
