<?xml version="1.0"?>
<!-- A 7-DOF KUKA LWR4-like arm written for Gantry. Dimensions from KUKA's published LWR4+ geometry:
     0.3105 m base to shoulder, 0.4 m shoulder to elbow, 0.39 m elbow to wrist,
     0.078 m wrist to flange; ranges ±170°/±120°, speed and torque limits from the
     LWR4+ data sheet; masses after Jubien, Gautier and Janot (2014), rounded;
     inertias of solid cylinders of radius 0.06 m about their centres;
     collision capsules of radius 0.06 m covering each link's length; at the wrist the
     forearm capsule stops 0.125 m short of the a5 axis, a capsule about that axis
     (link6) covers the joint, and the flange (link7) is a 0.045 m ball, so that
     link5 and link7 stay 11 mm apart at a5 = ±120° (the real wrist folds that far). -->
<robot name="lwr4">
  <link name="base">
    <inertial><origin xyz="0 0 0.055"/><mass value="2.0"/>
      <inertia ixx="0.0038" ixy="0" ixz="0" iyy="0.0038" iyz="0" izz="0.0036"/></inertial>
    <collision><origin xyz="0 0 0.055"/><geometry><cylinder radius="0.07" length="0.11"/></geometry></collision>
  </link>
  <joint name="a1" type="revolute">
    <parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0.1105"/><axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" velocity="1.919862" effort="176"/>
  </joint>
  <link name="link1">
    <inertial><origin xyz="0 0 0.1"/><mass value="2.7"/>
      <inertia ixx="0.01143" ixy="0" ixz="0" iyy="0.01143" iyz="0" izz="0.00486"/></inertial>
    <collision><origin xyz="0 0 0.1000"/><geometry><capsule radius="0.06" length="0.0800"/></geometry></collision>
  </link>
  <joint name="a2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 -1 0"/>
    <limit lower="-2.094395" upper="2.094395" velocity="1.919862" effort="176"/>
  </joint>
  <link name="link2">
    <inertial><origin xyz="0 0 0.1"/><mass value="2.7"/>
      <inertia ixx="0.01143" ixy="0" ixz="0" iyy="0.01143" iyz="0" izz="0.00486"/></inertial>
    <collision><origin xyz="0 0 0.1000"/><geometry><capsule radius="0.06" length="0.0800"/></geometry></collision>
  </link>
  <joint name="e1" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" velocity="2.234021" effort="100"/>
  </joint>
  <link name="link3">
    <inertial><origin xyz="0 0 0.1"/><mass value="2.7"/>
      <inertia ixx="0.01143" ixy="0" ixz="0" iyy="0.01143" iyz="0" izz="0.00486"/></inertial>
    <collision><origin xyz="0 0 0.1000"/><geometry><capsule radius="0.06" length="0.0800"/></geometry></collision>
  </link>
  <joint name="a3" type="revolute">
    <parent link="link3"/><child link="link4"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 1 0"/>
    <limit lower="-2.094395" upper="2.094395" velocity="2.234021" effort="100"/>
  </joint>
  <link name="link4">
    <inertial><origin xyz="0 0 0.1"/><mass value="2.7"/>
      <inertia ixx="0.0109856" ixy="0" ixz="0" iyy="0.0109856" iyz="0" izz="0.00486"/></inertial>
    <collision><origin xyz="0 0 0.0975"/><geometry><capsule radius="0.06" length="0.0750"/></geometry></collision>
  </link>
  <joint name="a4" type="revolute">
    <parent link="link4"/><child link="link5"/>
    <origin xyz="0 0 0.195"/><axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" velocity="3.560472" effort="100"/>
  </joint>
  <link name="link5">
    <inertial><origin xyz="0 0 0.1"/><mass value="1.7"/>
      <inertia ixx="0.00691687" ixy="0" ixz="0" iyy="0.00691687" iyz="0" izz="0.00306"/></inertial>
    <collision><origin xyz="0 0 0.0650"/><geometry><capsule radius="0.06" length="0.0100"/></geometry></collision>
  </link>
  <joint name="a5" type="revolute">
    <parent link="link5"/><child link="link6"/>
    <origin xyz="0 0 0.195"/><axis xyz="0 -1 0"/>
    <limit lower="-2.094395" upper="2.094395" velocity="3.211406" effort="30"/>
  </joint>
  <link name="link6">
    <inertial><origin xyz="0 0 0.02"/><mass value="1.6"/>
      <inertia ixx="0.0022512" ixy="0" ixz="0" iyy="0.0022512" iyz="0" izz="0.00288"/></inertial>
    <collision><origin xyz="0 0 0.0000"/><geometry><capsule radius="0.06" length="0.0780"/></geometry></collision>
  </link>
  <joint name="a6" type="revolute">
    <parent link="link6"/><child link="link7"/>
    <origin xyz="0 0 0.078"/><axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" velocity="3.211406" effort="30"/>
  </joint>
  <link name="link7">
    <inertial><origin xyz="0 0 0.015"/><mass value="0.3"/>
      <inertia ixx="0.0002925" ixy="0" ixz="0" iyy="0.0002925" iyz="0" izz="0.00054"/></inertial>
    <collision><origin xyz="0 0 0.0150"/><geometry><capsule radius="0.045" length="0.0000"/></geometry></collision>
  </link>
  <joint name="flange" type="fixed"><parent link="link7"/><child link="tool"/><origin xyz="0 0 0.03"/></joint>
  <link name="tool"/>
</robot>
