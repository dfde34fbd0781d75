<?xml version="1.0"?>
<!-- hri_demo kitchen object "mug": a simple cylinder, box collision shape (see PITFALLS: boxes grasp best). Units: metres, kilograms. -->
<robot name="mug">
  <link name="mug">
    <contact><lateral_friction value="1.0"/><spinning_friction value="0.002"/></contact>
    <inertial><origin xyz="0 0 0"/><mass value="0.088"/><inertia ixx="5.893e-05" iyy="5.893e-05" izz="4.599e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><cylinder radius="0.028" length="0.07"/></geometry><material name="mug_colour"><color rgba="0.8 0.1 0.1 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><box size="0.056 0.056 0.07"/></geometry></collision>
  </link>
</robot>
