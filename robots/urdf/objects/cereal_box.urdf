<?xml version="1.0"?>
<!-- hri_demo kitchen object "cereal_box": a simple box, box collision shape (see PITFALLS: boxes grasp best). Units: metres, kilograms. -->
<robot name="cereal_box">
  <link name="cereal_box">
    <contact><lateral_friction value="1.0"/><spinning_friction value="0.002"/></contact>
    <inertial><origin xyz="0 0 0"/><mass value="0.06"/><inertia ixx="5.450e-05" iyy="6.250e-05" izz="1.700e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><box size="0.05 0.03 0.1"/></geometry><material name="cereal_box_colour"><color rgba="0.55 0.2 0.7 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><box size="0.05 0.03 0.1"/></geometry></collision>
  </link>
</robot>
