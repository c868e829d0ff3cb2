<?xml version="1.0"?>
<!-- the prismatic two-jaw hand with its second jaw a mimic of the first (one motor, as a
     Franka hand); otherwise a prismatic two-jaw hand shaped like the built-in parallel gripper: each jaw a
     stalk (set 4 mm back from the closing face) and a pad box 20 x 26 mm whose inner face is
     at y = -+q -->
<robot name="mimic_jaw">
  <link name="palm">
    <collision><origin xyz="0 0 -0.033" rpy="0 0 0"/><geometry><box size="0.06 0.2 0.066"/></geometry></collision>
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <link name="jaw0">
    <collision><origin xyz="0 -0.012 0.01" rpy="0 0 0"/><geometry><box size="0.02 0.016 0.02"/></geometry></collision>
    <collision><origin xyz="0 -0.006 0.033" rpy="0 0 0"/><geometry><box size="0.02 0.012 0.026"/></geometry></collision>
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <joint name="slide0" type="prismatic"><parent link="palm"/><child link="jaw0"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 -1 0"/><limit lower="0.0" upper="0.04" effort="70.0" velocity="1"/></joint>
  <link name="jaw1">
    <collision><origin xyz="0 0.012 0.01" rpy="0 0 0"/><geometry><box size="0.02 0.016 0.02"/></geometry></collision>
    <collision><origin xyz="0 0.006 0.033" rpy="0 0 0"/><geometry><box size="0.02 0.012 0.026"/></geometry></collision>
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <joint name="slide1" type="prismatic"><parent link="palm"/><child link="jaw1"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="0.0" upper="0.04" effort="70.0" velocity="1"/><mimic joint="slide0" multiplier="1" offset="0"/></joint>
</robot>
