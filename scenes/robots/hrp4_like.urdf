<?xml version="1.0"?>
<!-- A 20-DOF humanoid of HRP-4's size (legs 2x6, arms 2x3, head 2) written for Gantry, for stairs: its
     legs are long against its feet (thigh and shank 0.30 m, sole 0.23 x 0.13 m), as on HRP-4 (Kaneko et
     al., IROS 2011: 1.51 m, 39 kg), so it can set one sole wholly on a step while the other stands wholly
     on the one below. The sizes are HRP-4's outline as published (height, mass, leg segment lengths);
     every other number (hip spacing 0.16 m, ankle 0.09 m over the sole, link masses summing to 42.5 kg,
     joint ranges, efforts 150/60/40/20 N m, speeds 6 rad/s) is a GUESS, not HRP-4's data; the ankles
     bend up to 1.5 rad (the knees bent 1.4 rad for stairs, a rear foot lifting far behind the hip
     needs that much). Inertias are
     diagonal, of uniform boxes and cylinders roughly the segments' size. Collision: boxes for pelvis,
     torso and feet (the foot box's bottom face is the sole), a sphere for the head, capsules (urdf-rs
     extension, axis = local z, length = cylinder part) for the limbs, with gaps at the joints. All frames
     parallel to the pelvis in the zero pose (x forward, y left, z up; legs straight, arms down); Hip-,
     Knee-, Ankle- and ElbowPitch about y (negative hip pitch swings the leg forward, positive knee pitch
     bends it), Hip-, Ankle- and ShoulderRoll about x, HipYaw and HeadYaw about z. Fixed frames: l_/r_sole
     (under the ankle, on the sole; the sole's centre is 0.02 m ahead), l_/r_gripper, gaze (on the
     head, 0.09 m ahead of the neck). Root link: pelvis (the simulator supplies the floating base).
     Written by hrp4_like.py beside it; no visuals. -->
<robot name="hrp4_like">
  <link name="pelvis">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="7"/>
      <inertia ixx="3.6633e-02" ixy="0" ixz="0" iyy="2.3333e-02" iyz="0" izz="4.3167e-02"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <geometry><box size="0.1 0.2 0.1"/></geometry>
    </collision>
  </link>
  <joint name="torso_joint" type="fixed">
    <parent link="pelvis"/>
    <child link="torso"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
  </joint>
  <link name="torso">
    <inertial>
      <origin xyz="-0.01 0 0.16" rpy="0 0 0"/>
      <mass value="11"/>
      <inertia ixx="1.5437e-01" ixy="0" ixz="0" iyy="1.1220e-01" iyz="0" izz="1.0157e-01"/>
    </inertial>
    <collision>
      <origin xyz="-0.01 0 0.17" rpy="0 0 0"/>
      <geometry><box size="0.18 0.26 0.28"/></geometry>
    </collision>
  </link>
  <joint name="HeadYaw" type="revolute">
    <parent link="torso"/>
    <child link="neck"/>
    <origin xyz="0 0 0.34" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.5" velocity="6.0" effort="20"/>
  </joint>
  <link name="neck">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="1.8000e-04" ixy="0" ixz="0" iyy="1.8000e-04" iyz="0" izz="1.8000e-04"/>
    </inertial>
  </link>
  <joint name="HeadPitch" type="revolute">
    <parent link="neck"/>
    <child link="head"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.6" upper="0.9" velocity="6.0" effort="20"/>
  </joint>
  <link name="head">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="1.0933e-02" ixy="0" ixz="0" iyy="1.2067e-02" iyz="0" izz="9.6667e-03"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><sphere radius="0.09"/></geometry>
    </collision>
  </link>
  <joint name="gaze_joint" type="fixed">
    <parent link="head"/>
    <child link="gaze"/>
    <origin xyz="0.09 0 0.1" rpy="0 0 0"/>
  </joint>
  <link name="gaze">
  </link>
  <joint name="LShoulderPitch" type="revolute">
    <parent link="torso"/>
    <child link="l_shoulder"/>
    <origin xyz="0 0.20 0.26" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.0" upper="1.0" velocity="6.0" effort="60"/>
  </joint>
  <link name="l_shoulder">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="1.8000e-04" ixy="0" ixz="0" iyy="1.8000e-04" iyz="0" izz="1.8000e-04"/>
    </inertial>
  </link>
  <joint name="LShoulderRoll" type="revolute">
    <parent link="l_shoulder"/>
    <child link="l_upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.2" upper="1.6" velocity="6.0" effort="60"/>
  </joint>
  <link name="l_upper_arm">
    <inertial>
      <origin xyz="0 0 -0.12" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="7.8000e-03" ixy="0" ixz="0" iyy="7.8000e-03" iyz="0" izz="1.2000e-03"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.125" rpy="0 0 0"/>
      <geometry><capsule radius="0.04" length="0.13"/></geometry>
    </collision>
  </link>
  <joint name="LElbowPitch" type="revolute">
    <parent link="l_upper_arm"/>
    <child link="l_forearm"/>
    <origin xyz="0 0 -0.25" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.4" upper="0.0" velocity="6.0" effort="40"/>
  </joint>
  <link name="l_forearm">
    <inertial>
      <origin xyz="0 0 -0.12" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="5.1062e-03" ixy="0" ixz="0" iyy="5.1062e-03" iyz="0" izz="6.1250e-04"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.13" rpy="0 0 0"/>
      <geometry><capsule radius="0.035" length="0.14"/></geometry>
    </collision>
  </link>
  <joint name="l_gripper_joint" type="fixed">
    <parent link="l_forearm"/>
    <child link="l_gripper"/>
    <origin xyz="0 0 -0.27" rpy="0 0 0"/>
  </joint>
  <link name="l_gripper">
  </link>
  <joint name="LHipYaw" type="revolute">
    <parent link="pelvis"/>
    <child link="l_hip_yaw"/>
    <origin xyz="0 0.08 -0.08" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.7" upper="0.7" velocity="6.0" effort="150"/>
  </joint>
  <link name="l_hip_yaw">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="1.8000e-04" ixy="0" ixz="0" iyy="1.8000e-04" iyz="0" izz="1.8000e-04"/>
    </inertial>
  </link>
  <joint name="LHipRoll" type="revolute">
    <parent link="l_hip_yaw"/>
    <child link="l_hip_roll"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.45" upper="0.6" velocity="6.0" effort="150"/>
  </joint>
  <link name="l_hip_roll">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="3.0000e-04" ixy="0" ixz="0" iyy="3.0000e-04" iyz="0" izz="3.0000e-04"/>
    </inertial>
  </link>
  <joint name="LHipPitch" type="revolute">
    <parent link="l_hip_roll"/>
    <child link="l_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="0.7" velocity="6.0" effort="150"/>
  </joint>
  <link name="l_thigh">
    <inertial>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <mass value="3.5"/>
      <inertia ixx="2.9400e-02" ixy="0" ixz="0" iyy="2.9400e-02" iyz="0" izz="6.3000e-03"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.17" rpy="0 0 0"/>
      <geometry><capsule radius="0.055" length="0.1"/></geometry>
    </collision>
  </link>
  <joint name="LKneePitch" type="revolute">
    <parent link="l_thigh"/>
    <child link="l_shin"/>
    <origin xyz="0 0 -0.3" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="2.5" velocity="6.0" effort="150"/>
  </joint>
  <link name="l_shin">
    <inertial>
      <origin xyz="0 0 -0.13" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="2.0313e-02" ixy="0" ixz="0" iyy="2.0313e-02" iyz="0" izz="3.1250e-03"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <geometry><capsule radius="0.045" length="0.13"/></geometry>
    </collision>
  </link>
  <joint name="LAnklePitch" type="revolute">
    <parent link="l_shin"/>
    <child link="l_ankle"/>
    <origin xyz="0 0 -0.3" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.0" velocity="6.0" effort="150"/>
  </joint>
  <link name="l_ankle">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="1.8000e-04" ixy="0" ixz="0" iyy="1.8000e-04" iyz="0" izz="1.8000e-04"/>
    </inertial>
  </link>
  <joint name="LAnkleRoll" type="revolute">
    <parent link="l_ankle"/>
    <child link="l_foot"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.6" upper="0.6" velocity="6.0" effort="150"/>
  </joint>
  <link name="l_foot">
    <inertial>
      <origin xyz="0.02 0 -0.06" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="2.0500e-03" ixy="0" ixz="0" iyy="5.6500e-03" iyz="0" izz="6.9800e-03"/>
    </inertial>
    <collision>
      <origin xyz="0.02 0 -0.08" rpy="0 0 0"/>
      <geometry><box size="0.23 0.13 0.02"/></geometry>
    </collision>
  </link>
  <joint name="l_sole_joint" type="fixed">
    <parent link="l_foot"/>
    <child link="l_sole"/>
    <origin xyz="0 0 -0.09" rpy="0 0 0"/>
  </joint>
  <link name="l_sole">
  </link>
  <joint name="RShoulderPitch" type="revolute">
    <parent link="torso"/>
    <child link="r_shoulder"/>
    <origin xyz="0 -0.20 0.26" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.0" upper="1.0" velocity="6.0" effort="60"/>
  </joint>
  <link name="r_shoulder">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="1.8000e-04" ixy="0" ixz="0" iyy="1.8000e-04" iyz="0" izz="1.8000e-04"/>
    </inertial>
  </link>
  <joint name="RShoulderRoll" type="revolute">
    <parent link="r_shoulder"/>
    <child link="r_upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.6" upper="0.2" velocity="6.0" effort="60"/>
  </joint>
  <link name="r_upper_arm">
    <inertial>
      <origin xyz="0 0 -0.12" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="7.8000e-03" ixy="0" ixz="0" iyy="7.8000e-03" iyz="0" izz="1.2000e-03"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.125" rpy="0 0 0"/>
      <geometry><capsule radius="0.04" length="0.13"/></geometry>
    </collision>
  </link>
  <joint name="RElbowPitch" type="revolute">
    <parent link="r_upper_arm"/>
    <child link="r_forearm"/>
    <origin xyz="0 0 -0.25" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.4" upper="0.0" velocity="6.0" effort="40"/>
  </joint>
  <link name="r_forearm">
    <inertial>
      <origin xyz="0 0 -0.12" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="5.1062e-03" ixy="0" ixz="0" iyy="5.1062e-03" iyz="0" izz="6.1250e-04"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.13" rpy="0 0 0"/>
      <geometry><capsule radius="0.035" length="0.14"/></geometry>
    </collision>
  </link>
  <joint name="r_gripper_joint" type="fixed">
    <parent link="r_forearm"/>
    <child link="r_gripper"/>
    <origin xyz="0 0 -0.27" rpy="0 0 0"/>
  </joint>
  <link name="r_gripper">
  </link>
  <joint name="RHipYaw" type="revolute">
    <parent link="pelvis"/>
    <child link="r_hip_yaw"/>
    <origin xyz="0 -0.08 -0.08" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.7" upper="0.7" velocity="6.0" effort="150"/>
  </joint>
  <link name="r_hip_yaw">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="1.8000e-04" ixy="0" ixz="0" iyy="1.8000e-04" iyz="0" izz="1.8000e-04"/>
    </inertial>
  </link>
  <joint name="RHipRoll" type="revolute">
    <parent link="r_hip_yaw"/>
    <child link="r_hip_roll"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.6" upper="0.45" velocity="6.0" effort="150"/>
  </joint>
  <link name="r_hip_roll">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="3.0000e-04" ixy="0" ixz="0" iyy="3.0000e-04" iyz="0" izz="3.0000e-04"/>
    </inertial>
  </link>
  <joint name="RHipPitch" type="revolute">
    <parent link="r_hip_roll"/>
    <child link="r_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="0.7" velocity="6.0" effort="150"/>
  </joint>
  <link name="r_thigh">
    <inertial>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <mass value="3.5"/>
      <inertia ixx="2.9400e-02" ixy="0" ixz="0" iyy="2.9400e-02" iyz="0" izz="6.3000e-03"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.17" rpy="0 0 0"/>
      <geometry><capsule radius="0.055" length="0.1"/></geometry>
    </collision>
  </link>
  <joint name="RKneePitch" type="revolute">
    <parent link="r_thigh"/>
    <child link="r_shin"/>
    <origin xyz="0 0 -0.3" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="2.5" velocity="6.0" effort="150"/>
  </joint>
  <link name="r_shin">
    <inertial>
      <origin xyz="0 0 -0.13" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="2.0313e-02" ixy="0" ixz="0" iyy="2.0313e-02" iyz="0" izz="3.1250e-03"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <geometry><capsule radius="0.045" length="0.13"/></geometry>
    </collision>
  </link>
  <joint name="RAnklePitch" type="revolute">
    <parent link="r_shin"/>
    <child link="r_ankle"/>
    <origin xyz="0 0 -0.3" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.0" velocity="6.0" effort="150"/>
  </joint>
  <link name="r_ankle">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="1.8000e-04" ixy="0" ixz="0" iyy="1.8000e-04" iyz="0" izz="1.8000e-04"/>
    </inertial>
  </link>
  <joint name="RAnkleRoll" type="revolute">
    <parent link="r_ankle"/>
    <child link="r_foot"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.6" upper="0.6" velocity="6.0" effort="150"/>
  </joint>
  <link name="r_foot">
    <inertial>
      <origin xyz="0.02 0 -0.06" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="2.0500e-03" ixy="0" ixz="0" iyy="5.6500e-03" iyz="0" izz="6.9800e-03"/>
    </inertial>
    <collision>
      <origin xyz="0.02 0 -0.08" rpy="0 0 0"/>
      <geometry><box size="0.23 0.13 0.02"/></geometry>
    </collision>
  </link>
  <joint name="r_sole_joint" type="fixed">
    <parent link="r_foot"/>
    <child link="r_sole"/>
    <origin xyz="0 0 -0.09" rpy="0 0 0"/>
  </joint>
  <link name="r_sole">
  </link>
</robot>
