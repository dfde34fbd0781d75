<?xml version="1.0"?>
<!-- hri_demo kitchen object "teabag": a simple box, box collision shape (see PITFALLS: boxes grasp best). Units: metres, kilograms. -->
<robot name="teabag">
  <link name="teabag">
    <contact><lateral_friction value="1.0"/><spinning_friction value="0.002"/></contact>
    <inertial><origin xyz="0 0 0"/><mass value="0.05"/><inertia ixx="6.771e-06" iyy="1.010e-05" izz="1.354e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><box size="0.045 0.035 0.02"/></geometry><material name="teabag_colour"><color rgba="0.2 0.65 0.2 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><box size="0.045 0.035 0.02"/></geometry></collision>
  </link>
</robot>
