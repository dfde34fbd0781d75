<?xml version="1.0"?>
<!-- hri_demo kitchen object "cup": a simple cylinder, box collision shape (see PITFALLS: boxes grasp best). Units: metres, kilograms. -->
<robot name="cup">
  <link name="cup">
    <contact><lateral_friction value="1.0"/><spinning_friction value="0.002"/></contact>
    <inertial><origin xyz="0 0 0"/><mass value="0.06"/><inertia ixx="3.050e-05" iyy="3.050e-05" izz="2.500e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><cylinder radius="0.025" length="0.06"/></geometry><material name="cup_colour"><color rgba="0.95 0.95 0.95 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><box size="0.05 0.05 0.06"/></geometry></collision>
  </link>
</robot>
