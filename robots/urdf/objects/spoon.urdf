<?xml version="1.0"?>
<!-- hri_demo kitchen object "spoon": a simple box, box collision shape (see PITFALLS: boxes grasp best). Units: metres, kilograms. -->
<robot name="spoon">
  <link name="spoon">
    <contact><lateral_friction value="1.0"/><spinning_friction value="0.002"/></contact>
    <inertial><origin xyz="0 0 0"/><mass value="0.05"/><inertia ixx="2.700e-06" iyy="4.302e-05" izz="4.302e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><box size="0.064 0.018 0.018"/></geometry><material name="spoon_colour"><color rgba="0.1 0.8 0.8 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><box size="0.064 0.018 0.018"/></geometry></collision>
  </link>
</robot>
