<?xml version="1.0"?>
<!-- hri_demo kitchen object "plate": a simple cylinder, box collision shape (see PITFALLS: boxes grasp best). Units: metres, kilograms. -->
<robot name="plate">
  <link name="plate">
    <contact><lateral_friction value="1.0"/><spinning_friction value="0.002"/></contact>
    <inertial><origin xyz="0 0 0"/><mass value="0.05"/><inertia ixx="1.594e-05" iyy="1.594e-05" izz="3.000e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><cylinder radius="0.03" length="0.015"/></geometry><material name="plate_colour"><color rgba="0.95 0.6 0.7 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><box size="0.06 0.06 0.015"/></geometry></collision>
  </link>
</robot>
