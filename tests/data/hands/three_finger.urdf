<?xml version="1.0"?>
<robot name="three_finger">
  <link name="palm">
    <collision><origin xyz="0 0 -0.01" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.02"/></geometry></collision>
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <link name="f0_link0">
    <collision><origin xyz="0 0 0.025" rpy="0 0 0"/><geometry><box size="0.012 0.014 0.05"/></geometry></collision>
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <joint name="f0_j0" type="revolute"><parent link="palm"/><child link="f0_link0"/><origin xyz="0.045 0.0 0" rpy="0 0 0.0"/><axis xyz="0 1 0"/><limit lower="-1.2" upper="0.5" effort="2.0" velocity="1"/></joint>
  <link name="f0_link1">
    <collision><origin xyz="0 0 0.02" rpy="0 0 0"/><geometry><box size="0.012 0.014 0.04"/></geometry></collision>
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <joint name="f0_j1" type="revolute"><parent link="f0_link0"/><child link="f0_link1"/><origin xyz="0 0 0.05" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-1.4" upper="0.2" effort="2.0" velocity="1"/></joint>
  <link name="f0_link2">
    <collision><origin xyz="0 0 0.0125" rpy="0 0 0"/><geometry><box size="0.012 0.014 0.025"/></geometry></collision>
    <collision><origin xyz="0 0 0.025" rpy="0 0 0"/><geometry><sphere radius="0.007"/></geometry></collision>
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <joint name="f0_j2" type="revolute"><parent link="f0_link1"/><child link="f0_link2"/><origin xyz="0 0 0.04" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-1.4" upper="0.2" effort="2.0" velocity="1"/></joint>
  <link name="f1_link0">
    <collision><origin xyz="0 0 0.025" rpy="0 0 0"/><geometry><box size="0.012 0.014 0.05"/></geometry></collision>
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <joint name="f1_j0" type="revolute"><parent link="palm"/><child link="f1_link0"/><origin xyz="-0.02249999999999999 0.03897114317029974 0" rpy="0 0 2.0943951023931953"/><axis xyz="0 1 0"/><limit lower="-1.2" upper="0.5" effort="2.0" velocity="1"/></joint>
  <link name="f1_link1">
    <collision><origin xyz="0 0 0.02" rpy="0 0 0"/><geometry><box size="0.012 0.014 0.04"/></geometry></collision>
    <collision><origin xyz="0 0 0.04" rpy="0 0 0"/><geometry><sphere radius="0.007"/></geometry></collision>
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <joint name="f1_j1" type="revolute"><parent link="f1_link0"/><child link="f1_link1"/><origin xyz="0 0 0.05" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-1.4" upper="0.2" effort="2.0" velocity="1"/></joint>
  <link name="f2_link0">
    <collision><origin xyz="0 0 0.025" rpy="0 0 0"/><geometry><box size="0.012 0.014 0.05"/></geometry></collision>
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <joint name="f2_j0" type="revolute"><parent link="palm"/><child link="f2_link0"/><origin xyz="-0.02250000000000002 -0.038971143170299725 0" rpy="0 0 4.1887902047863905"/><axis xyz="0 1 0"/><limit lower="-1.2" upper="0.5" effort="2.0" velocity="1"/></joint>
  <link name="f2_link1">
    <collision><origin xyz="0 0 0.02" rpy="0 0 0"/><geometry><box size="0.012 0.014 0.04"/></geometry></collision>
    <collision><origin xyz="0 0 0.04" rpy="0 0 0"/><geometry><sphere radius="0.007"/></geometry></collision>
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <joint name="f2_j1" type="revolute"><parent link="f2_link0"/><child link="f2_link1"/><origin xyz="0 0 0.05" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-1.4" upper="0.2" effort="2.0" velocity="1"/></joint>
</robot>
