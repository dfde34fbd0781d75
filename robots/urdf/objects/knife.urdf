<?xml version="1.0"?>
<!-- hri_demo kitchen object "knife": a simple box, box collision shape (see PITFALLS: boxes grasp best). Units: metres, kilograms. -->
<robot name="knife">
  <link name="knife">
    <contact><lateral_friction value="1.0"/><spinning_friction value="0.002"/></contact>
    <inertial><origin xyz="0 0 0"/><mass value="0.05"/><inertia ixx="2.133e-06" iyy="5.148e-05" izz="5.148e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><box size="0.064 0.018 0.018"/></geometry><material name="knife_colour"><color rgba="0.85 0.15 0.55 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><box size="0.064 0.018 0.018"/></geometry></collision>
  </link>
</robot>
