<?xml version="1.0"?>
<!-- hri_demo kitchen object "juice": a simple box, box collision shape (see PITFALLS: boxes grasp best). Units: metres, kilograms. -->
<robot name="juice">
  <link name="juice">
    <contact><lateral_friction value="1.0"/><spinning_friction value="0.002"/></contact>
    <inertial><origin xyz="0 0 0"/><mass value="0.073"/><inertia ixx="6.159e-05" iyy="6.159e-05" izz="2.464e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><box size="0.045 0.045 0.09"/></geometry><material name="juice_colour"><color rgba="1.0 0.75 0.0 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><box size="0.045 0.045 0.09"/></geometry></collision>
  </link>
</robot>
