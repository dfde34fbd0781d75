<?xml version="1.0"?>
<!-- hri_demo kitchen object "coffee_jar": a simple cylinder, box collision shape (see PITFALLS: boxes grasp best). Units: metres, kilograms. -->
<robot name="coffee_jar">
  <link name="coffee_jar">
    <contact><lateral_friction value="1.0"/><spinning_friction value="0.002"/></contact>
    <inertial><origin xyz="0 0 0"/><mass value="0.1"/><inertia ixx="7.947e-05" iyy="7.947e-05" izz="5.227e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><cylinder radius="0.028" length="0.08"/></geometry><material name="coffee_jar_colour"><color rgba="0.45 0.25 0.1 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><box size="0.056 0.056 0.08"/></geometry></collision>
  </link>
</robot>
