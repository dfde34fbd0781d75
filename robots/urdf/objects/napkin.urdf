<?xml version="1.0"?>
<!-- hri_demo kitchen object "napkin": a simple box, box collision shape (see PITFALLS: boxes grasp best). Units: metres, kilograms. -->
<robot name="napkin">
  <link name="napkin">
    <contact><lateral_friction value="1.0"/><spinning_friction value="0.002"/></contact>
    <inertial><origin xyz="0 0 0"/><mass value="0.05"/><inertia ixx="1.083e-05" iyy="1.083e-05" izz="2.083e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><box size="0.05 0.05 0.01"/></geometry><material name="napkin_colour"><color rgba="0.9 0.9 0.7 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><box size="0.05 0.05 0.01"/></geometry></collision>
  </link>
</robot>
