<?xml version="1.0"?>
<!-- hri_demo kitchen object "glass": a simple cylinder, box collision shape (see PITFALLS: boxes grasp best). Units: metres, kilograms. -->
<robot name="glass">
  <link name="glass">
    <contact><lateral_friction value="1.0"/><spinning_friction value="0.002"/></contact>
    <inertial><origin xyz="0 0 0"/><mass value="0.062"/><inertia ixx="4.307e-05" iyy="4.307e-05" izz="2.001e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><cylinder radius="0.022" length="0.08"/></geometry><material name="glass_colour"><color rgba="0.55 0.85 0.95 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><box size="0.044 0.044 0.08"/></geometry></collision>
  </link>
</robot>
