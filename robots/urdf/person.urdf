<?xml version="1.0"?>
<!-- hri_demo simulated person: walks along the counter (prismatic walk_x) and works with one arm.
     Frame: the base sits at the counter-top height (z = 0 in the world), facing +y (the counter).
     Legs hang to the floor 0.75 m below. Arm chain (right arm, +x side): shoulder_yaw (z),
     shoulder_pitch (x), elbow (x), wrist (x); upper arm 0.32 m, forearm 0.30 m, hand 0.08 m.
     Units: metres, kilograms, radians. -->
<robot name="person">
  <material name="skin"><color rgba="0.93 0.76 0.62 1"/></material>
  <material name="shirt"><color rgba="0.15 0.45 0.75 1"/></material>
  <material name="trousers"><color rgba="0.20 0.20 0.28 1"/></material>
  <link name="root">
    <inertial><mass value="0.0"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="walk_x" type="prismatic">
    <parent link="root"/><child link="body"/><axis xyz="1 0 0"/>
    <limit lower="-0.8" upper="1.0" effort="5000" velocity="1.0"/>
  </joint>
  <link name="body">
    <inertial><origin xyz="0 0 0.2"/><mass value="40"/><inertia ixx="2" iyy="2" izz="2" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.40"/><geometry><box size="0.30 0.18 0.70"/></geometry><material name="trousers"/></visual>
    <visual><origin xyz="0 0 0.22"/><geometry><box size="0.36 0.20 0.54"/></geometry><material name="shirt"/></visual>
    <visual><origin xyz="0 0 0.60"/><geometry><sphere radius="0.11"/></geometry><material name="skin"/></visual>
    <visual><origin xyz="-0.21 0 0.17"/><geometry><box size="0.07 0.07 0.44"/></geometry><material name="shirt"/></visual>
    <collision><origin xyz="0 0 0.22"/><geometry><box size="0.36 0.20 0.54"/></geometry></collision>
    <collision><origin xyz="0 0 0.60"/><geometry><sphere radius="0.11"/></geometry></collision>
  </link>
  <joint name="shoulder_yaw" type="revolute">
    <parent link="body"/><child link="shoulder"/><origin xyz="0.22 0.0 0.42"/><axis xyz="0 0 1"/>
    <limit lower="-1.6" upper="1.6" effort="500" velocity="3.0"/>
  </joint>
  <link name="shoulder">
    <inertial><mass value="0.5"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><sphere radius="0.05"/></geometry><material name="shirt"/></visual>
  </link>
  <joint name="shoulder_pitch" type="revolute">
    <parent link="shoulder"/><child link="upper_arm"/><axis xyz="1 0 0"/>
    <limit lower="-2.6" upper="1.8" effort="500" velocity="3.0"/>
  </joint>
  <link name="upper_arm">
    <inertial><origin xyz="0 0.16 0"/><mass value="2.0"/><inertia ixx="0.02" iyy="0.002" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0.16 0" rpy="1.5708 0 0"/><geometry><cylinder radius="0.04" length="0.32"/></geometry><material name="shirt"/></visual>
    <collision><origin xyz="0 0.16 0" rpy="1.5708 0 0"/><geometry><cylinder radius="0.035" length="0.26"/></geometry></collision>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/><child link="forearm"/><origin xyz="0 0.32 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.2" upper="2.8" effort="300" velocity="3.0"/>
  </joint>
  <link name="forearm">
    <inertial><origin xyz="0 0.15 0"/><mass value="1.2"/><inertia ixx="0.01" iyy="0.001" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0.15 0" rpy="1.5708 0 0"/><geometry><cylinder radius="0.032" length="0.30"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0 0.15 0" rpy="1.5708 0 0"/><geometry><cylinder radius="0.03" length="0.24"/></geometry></collision>
  </link>
  <joint name="wrist" type="revolute">
    <parent link="forearm"/><child link="hand"/><origin xyz="0 0.30 0"/><axis xyz="1 0 0"/>
    <limit lower="-3.0" upper="3.0" effort="200" velocity="4.0"/>
  </joint>
  <link name="hand">
    <inertial><origin xyz="0 0.04 0"/><mass value="0.4"/><inertia ixx="0.0005" iyy="0.0005" izz="0.0005" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0.04 0"/><geometry><box size="0.08 0.08 0.025"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0 0.04 0"/><geometry><box size="0.08 0.08 0.025"/></geometry></collision>
  </link>
</robot>
