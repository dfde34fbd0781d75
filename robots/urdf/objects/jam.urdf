<?xml version="1.0"?>
<!-- hri_demo kitchen object "jam": a simple cylinder, box collision shape (see PITFALLS: boxes grasp best). Units: metres, kilograms. -->
<robot name="jam">
  <link name="jam">
    <contact><lateral_friction value="1.0"/><spinning_friction value="0.002"/></contact>
    <inertial><origin xyz="0 0 0"/><mass value="0.055"/><inertia ixx="2.706e-05" iyy="2.706e-05" izz="2.112e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><cylinder radius="0.024" length="0.06"/></geometry><material name="jam_colour"><color rgba="0.55 0.05 0.2 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><box size="0.048 0.048 0.06"/></geometry></collision>
  </link>
</robot>
