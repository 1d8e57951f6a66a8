<?xml version="1.0"?>
<!-- A holonomic mobile base for formations (TCMP-MO scene (c)): a disc
     0.15 m in radius and 0.3 m tall that translates freely in the plane,
     modelled as two prismatic joints (x, then y) from the world frame.
     Speeds 1 m/s; the body is a 20 kg cylinder; `center` is the disc's
     centre at half height, the point a formation's centroid is made of. -->
<robot name="holonomic_disc">
  <link name="world"/>
  <link name="carriage_x">
    <inertial><mass value="0.1"/><inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="x" type="prismatic">
    <parent link="world"/><child link="carriage_x"/>
    <axis xyz="1 0 0"/>
    <limit lower="-10" upper="10" velocity="1.0" effort="200"/>
  </joint>
  <link name="body">
    <inertial><origin xyz="0 0 0.15"/><mass value="20"/>
      <inertia ixx="0.2625" iyy="0.2625" izz="0.225" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.15"/><geometry><cylinder radius="0.15" length="0.3"/></geometry></visual>
    <collision><origin xyz="0 0 0.15"/><geometry><cylinder radius="0.15" length="0.3"/></geometry></collision>
  </link>
  <joint name="y" type="prismatic">
    <parent link="carriage_x"/><child link="body"/>
    <axis xyz="0 1 0"/>
    <limit lower="-10" upper="10" velocity="1.0" effort="200"/>
  </joint>
  <link name="center"/>
  <joint name="center_joint" type="fixed">
    <parent link="body"/><child link="center"/>
    <origin xyz="0 0 0.15"/>
  </joint>
</robot>
