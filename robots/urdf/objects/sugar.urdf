<?xml version="1.0"?>
<!-- hri_demo kitchen object "sugar": a simple box, box collision shape (see PITFALLS: boxes grasp best). Units: metres, kilograms. -->
<robot name="sugar">
  <link name="sugar">
    <contact><lateral_friction value="1.0"/><spinning_friction value="0.002"/></contact>
    <inertial><origin xyz="0 0 0"/><mass value="0.05"/><inertia ixx="2.552e-05" iyy="2.885e-05" izz="1.354e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><box size="0.045 0.035 0.07"/></geometry><material name="sugar_colour"><color rgba="0.95 0.88 0.3 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><box size="0.045 0.035 0.07"/></geometry></collision>
  </link>
</robot>
