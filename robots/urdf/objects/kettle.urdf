<?xml version="1.0"?>
<!-- hri_demo kitchen object "kettle": a simple cylinder, box collision shape (see PITFALLS: boxes grasp best). Units: metres, kilograms. -->
<robot name="kettle">
  <link name="kettle">
    <contact><lateral_friction value="1.0"/><spinning_friction value="0.002"/></contact>
    <inertial><origin xyz="0 0 0"/><mass value="0.144"/><inertia ixx="1.632e-04" iyy="1.632e-04" izz="8.640e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><cylinder radius="0.03" length="0.1"/></geometry><material name="kettle_colour"><color rgba="0.55 0.55 0.62 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><box size="0.06 0.06 0.1"/></geometry></collision>
  </link>
</robot>
