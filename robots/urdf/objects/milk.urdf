<?xml version="1.0"?>
<!-- hri_demo kitchen object "milk": a simple box, box collision shape (see PITFALLS: boxes grasp best). Units: metres, kilograms. -->
<robot name="milk">
  <link name="milk">
    <contact><lateral_friction value="1.0"/><spinning_friction value="0.002"/></contact>
    <inertial><origin xyz="0 0 0"/><mass value="0.081"/><inertia ixx="8.117e-05" iyy="8.117e-05" izz="2.734e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><box size="0.045 0.045 0.1"/></geometry><material name="milk_colour"><color rgba="0.25 0.4 0.95 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><box size="0.045 0.045 0.1"/></geometry></collision>
  </link>
</robot>
