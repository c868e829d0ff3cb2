<?xml version="1.0"?>
<robot name="two_finger_revolute">
  <link name="palm">
    <collision><origin xyz="0 0 -0.01" rpy="0 0 0"/><geometry><box size="0.04 0.1 0.02"/></geometry></collision>
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <link name="finger0">
    <collision><origin xyz="0 0 0.04" rpy="0 0 0"/><geometry><box size="0.016 0.012 0.08"/></geometry></collision>
    <collision><origin xyz="0 0 0.08" rpy="0 0 0"/><geometry><sphere radius="0.008"/></geometry></collision>
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <joint name="j0" type="revolute"><parent link="palm"/><child link="finger0"/><origin xyz="0 -0.04 0" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="-0.3" upper="0.8" effort="5.0" velocity="1"/></joint>
  <link name="finger1">
    <collision><origin xyz="0 0 0.04" rpy="0 0 0"/><geometry><box size="0.016 0.012 0.08"/></geometry></collision>
    <collision><origin xyz="0 0 0.08" rpy="0 0 0"/><geometry><sphere radius="0.008"/></geometry></collision>
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <joint name="j1" type="revolute"><parent link="palm"/><child link="finger1"/><origin xyz="0 0.04 0" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="-0.8" upper="0.3" effort="5.0" velocity="1"/></joint>
</robot>
