<?xml version="1.0"?>
<!-- A 24-DOF NAO-H25-like humanoid (head 2, arms 2x5, legs 2x6) written for Gantry.
     Kinematics from Aldebaran/SoftBank's published NAO H25 V4/V5 link table: NeckOffsetZ 126.5 mm,
     ShoulderOffsetY 98, ShoulderOffsetZ 100, UpperArmLength 105, ElbowOffsetY 15, LowerArmLength 55.95,
     HandOffsetX 57.75, HandOffsetZ 12.31, HipOffsetZ 85, HipOffsetY 50, ThighLength 100, TibiaLength 102.9,
     FootHeight 45.19; top camera (gaze) at 58.71/0/63.64 mm from HeadPitch. All joint frames are parallel
     to the torso frame in the zero pose (x forward, y left, z up; legs straight, arms pointing forward).
     Axes as on NAO in that pose: *Pitch about y; HeadYaw about z; ShoulderRoll and ElbowRoll about z and
     ElbowYaw and WristYaw about x (the arm names refer to the arms-down pose); HipRoll/AnkleRoll about x;
     Hip-YawPitch about (0, 1, -1)/sqrt2 on the left and (0, 1, 1)/sqrt2 on the right (45 deg in the y-z
     plane). RHipYawPitch is an independent joint here (on the real robot it is slaved to LHipYawPitch).
     Joint ranges: the published V4/V5 joint tables in radians (left/right asymmetric leg ranges kept).
     Velocity limits: motor no-load speed / gear ratio, from the V4/V5 motor table (type 1 22NT82213P
     8300 rpm, type 2 17N88208E 8400 rpm, type 3 16GT83210E 10700 rpm; ratios 201.3, 130.85, 150.27,
     173.22, 50.61), recalled from the documentation and rounded. Effort limits: stall torque x gear
     ratio x 0.5; the 0.5 derating (gear efficiency, current limit) is a GUESS, not a published figure.
     Masses and centres of mass after the NAO H25 V4 masses page (link-frame coordinates, torso 1.050 kg,
     total 5.27 kg), recalled from the documentation (grams and tenths of a mm may be off); the right side
     is the exact mirror of the left (the published right-side values differ by a few tenths of a mm).
     Inertias are NOT the published tensors: each is diagonal in the link frame, from a uniform solid of
     roughly the segment's size about its CoM (sizes guessed): boxes torso 0.10x0.13x0.17, head 0.11x0.12x0.11,
     hand 0.07x0.045x0.035, foot 0.16x0.088x0.03, shoulder/pelvis/hip/ankle boxes with 4-5 cm sides; cylinders
     (radius x length, along the segment) neck 15x50 mm, upper arm 25x105, elbow 20x40, forearm 22x60,
     thigh 35x100, tibia 30x100.
     Collision geometry (capsules: urdf-rs extension, axis = local z, length = cylinder part only; boxes)
     is guessed from the robot's outer shape: torso box 0.10x0.13x0.15, head capsule r 0.055 across y,
     limb capsules along each segment leaving small gaps at the joints, foot boxes 0.16x0.088x0.015 whose
     bottom face is the sole. Small joint links (neck, shoulder, elbow, pelvis, hip, ankle) carry mass
     only. No hand (LHand/RHand) DOF. Fixed frames: gaze, l_/r_gripper, l_/r_sole. Root link: torso (no
     world link, no floating joint: the simulator supplies the floating base). No visuals. -->
<robot name="nao_like">

  <!-- ============================== torso & head ============================== -->
  <link name="torso">
    <inertial>
      <origin xyz="-0.00413 0 0.04342" rpy="0 0 0"/>
      <mass value="1.04956"/>
      <inertia ixx="4.0058e-03" ixy="0" ixz="0" iyy="3.4023e-03" iyz="0" izz="2.3528e-03"/>
    </inertial>
    <collision>
      <origin xyz="-0.01 0 0.04" rpy="0 0 0"/>
      <geometry><box size="0.1 0.13 0.15"/></geometry>
    </collision>
  </link>
  <joint name="HeadYaw" type="revolute">
    <parent link="torso"/>
    <child link="neck"/>
    <origin xyz="0 0 0.1265" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0857" upper="2.0857" velocity="7.457" effort="1.074"/>
  </joint>
  <link name="neck">
    <inertial>
      <origin xyz="-0.00001 0 -0.02742" rpy="0 0 0"/>
      <mass value="0.07842"/>
      <inertia ixx="2.0749e-05" ixy="0" ixz="0" iyy="2.0749e-05" iyz="0" izz="8.8222e-06"/>
    </inertial>
  </link>
  <joint name="HeadPitch" type="revolute">
    <parent link="neck"/>
    <child link="head"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.672" upper="0.5149" velocity="6.469" effort="1.239"/>
  </joint>
  <link name="head">
    <inertial>
      <origin xyz="-0.00112 0 0.05258" rpy="0 0 0"/>
      <mass value="0.60533"/>
      <inertia ixx="1.3368e-03" ixy="0" ixz="0" iyy="1.2207e-03" iyz="0" izz="1.3368e-03"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.064" rpy="1.5707963 0 0"/>
      <geometry><capsule radius="0.055" length="0.03"/></geometry>
    </collision>
  </link>
  <link name="gaze"/>
  <joint name="gaze_joint" type="fixed">
    <parent link="head"/>
    <child link="gaze"/>
    <origin xyz="0.05871 0 0.06364" rpy="0 0 0"/>
  </joint>

  <!-- ============================== left arm ============================== -->
  <joint name="LShoulderPitch" type="revolute">
    <parent link="torso"/>
    <child link="l_shoulder"/>
    <origin xyz="0 0.098 0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0857" upper="2.0857" velocity="7.457" effort="1.074"/>
  </joint>
  <link name="l_shoulder">
    <inertial>
      <origin xyz="-0.00165 -0.02663 0.00014" rpy="0 0 0"/>
      <mass value="0.09304"/>
      <inertia ixx="3.1789e-05" ixy="0" ixz="0" iyy="2.4811e-05" iyz="0" izz="3.1789e-05"/>
    </inertial>
  </link>
  <joint name="LShoulderRoll" type="revolute">
    <parent link="l_shoulder"/>
    <child link="l_biceps"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.3142" upper="1.3265" velocity="6.469" effort="1.239"/>
  </joint>
  <link name="l_biceps">
    <inertial>
      <origin xyz="0.02455 0.00563 0.0033" rpy="0 0 0"/>
      <mass value="0.15777"/>
      <inertia ixx="4.9303e-05" ixy="0" ixz="0" iyy="1.6960e-04" iyz="0" izz="1.6960e-04"/>
    </inertial>
    <collision>
      <origin xyz="0.0325 0.0075 0" rpy="0 1.5707963 0"/>
      <geometry><capsule radius="0.025" length="0.045"/></geometry>
    </collision>
  </link>
  <joint name="LElbowYaw" type="revolute">
    <parent link="l_biceps"/>
    <child link="l_elbow"/>
    <origin xyz="0.105 0.015 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.0857" upper="2.0857" velocity="7.457" effort="1.074"/>
  </joint>
  <link name="l_elbow">
    <inertial>
      <origin xyz="-0.02744 0 -0.00014" rpy="0 0 0"/>
      <mass value="0.06483"/>
      <inertia ixx="1.2966e-05" ixy="0" ixz="0" iyy="1.5127e-05" iyz="0" izz="1.5127e-05"/>
    </inertial>
  </link>
  <joint name="LElbowRoll" type="revolute">
    <parent link="l_elbow"/>
    <child link="l_forearm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5446" upper="-0.0349" velocity="6.469" effort="1.239"/>
  </joint>
  <link name="l_forearm">
    <inertial>
      <origin xyz="0.02556 0.00281 0.00076" rpy="0 0 0"/>
      <mass value="0.07761"/>
      <inertia ixx="1.8782e-05" ixy="0" ixz="0" iyy="3.2674e-05" iyz="0" izz="3.2674e-05"/>
    </inertial>
    <collision>
      <origin xyz="0.035 0 0" rpy="0 1.5707963 0"/>
      <geometry><capsule radius="0.022" length="0.02"/></geometry>
    </collision>
  </link>
  <joint name="LWristYaw" type="revolute">
    <parent link="l_forearm"/>
    <child link="l_wrist"/>
    <origin xyz="0.05595 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.8238" upper="1.8238" velocity="17.381" effort="0.238"/>
  </joint>
  <link name="l_wrist">
    <inertial>
      <origin xyz="0.03434 -0.00088 0.00308" rpy="0 0 0"/>
      <mass value="0.18533"/>
      <inertia ixx="5.0194e-05" ixy="0" ixz="0" iyy="9.4596e-05" iyz="0" izz="1.0695e-04"/>
    </inertial>
    <collision>
      <origin xyz="0.04 0 -0.008" rpy="0 1.5707963 0"/>
      <geometry><capsule radius="0.022" length="0.04"/></geometry>
    </collision>
  </link>
  <link name="l_gripper"/>
  <joint name="l_gripper_joint" type="fixed">
    <parent link="l_wrist"/>
    <child link="l_gripper"/>
    <origin xyz="0.05775 0 -0.01231" rpy="0 0 0"/>
  </joint>

  <!-- ============================== right arm ============================== -->
  <joint name="RShoulderPitch" type="revolute">
    <parent link="torso"/>
    <child link="r_shoulder"/>
    <origin xyz="0 -0.098 0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0857" upper="2.0857" velocity="7.457" effort="1.074"/>
  </joint>
  <link name="r_shoulder">
    <inertial>
      <origin xyz="-0.00165 0.02663 0.00014" rpy="0 0 0"/>
      <mass value="0.09304"/>
      <inertia ixx="3.1789e-05" ixy="0" ixz="0" iyy="2.4811e-05" iyz="0" izz="3.1789e-05"/>
    </inertial>
  </link>
  <joint name="RShoulderRoll" type="revolute">
    <parent link="r_shoulder"/>
    <child link="r_biceps"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.3265" upper="0.3142" velocity="6.469" effort="1.239"/>
  </joint>
  <link name="r_biceps">
    <inertial>
      <origin xyz="0.02455 -0.00563 0.0033" rpy="0 0 0"/>
      <mass value="0.15777"/>
      <inertia ixx="4.9303e-05" ixy="0" ixz="0" iyy="1.6960e-04" iyz="0" izz="1.6960e-04"/>
    </inertial>
    <collision>
      <origin xyz="0.0325 -0.0075 0" rpy="0 1.5707963 0"/>
      <geometry><capsule radius="0.025" length="0.045"/></geometry>
    </collision>
  </link>
  <joint name="RElbowYaw" type="revolute">
    <parent link="r_biceps"/>
    <child link="r_elbow"/>
    <origin xyz="0.105 -0.015 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.0857" upper="2.0857" velocity="7.457" effort="1.074"/>
  </joint>
  <link name="r_elbow">
    <inertial>
      <origin xyz="-0.02744 0 -0.00014" rpy="0 0 0"/>
      <mass value="0.06483"/>
      <inertia ixx="1.2966e-05" ixy="0" ixz="0" iyy="1.5127e-05" iyz="0" izz="1.5127e-05"/>
    </inertial>
  </link>
  <joint name="RElbowRoll" type="revolute">
    <parent link="r_elbow"/>
    <child link="r_forearm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.0349" upper="1.5446" velocity="6.469" effort="1.239"/>
  </joint>
  <link name="r_forearm">
    <inertial>
      <origin xyz="0.02556 -0.00281 0.00076" rpy="0 0 0"/>
      <mass value="0.07761"/>
      <inertia ixx="1.8782e-05" ixy="0" ixz="0" iyy="3.2674e-05" iyz="0" izz="3.2674e-05"/>
    </inertial>
    <collision>
      <origin xyz="0.035 0 0" rpy="0 1.5707963 0"/>
      <geometry><capsule radius="0.022" length="0.02"/></geometry>
    </collision>
  </link>
  <joint name="RWristYaw" type="revolute">
    <parent link="r_forearm"/>
    <child link="r_wrist"/>
    <origin xyz="0.05595 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.8238" upper="1.8238" velocity="17.381" effort="0.238"/>
  </joint>
  <link name="r_wrist">
    <inertial>
      <origin xyz="0.03434 0.00088 0.00308" rpy="0 0 0"/>
      <mass value="0.18533"/>
      <inertia ixx="5.0194e-05" ixy="0" ixz="0" iyy="9.4596e-05" iyz="0" izz="1.0695e-04"/>
    </inertial>
    <collision>
      <origin xyz="0.04 0 -0.008" rpy="0 1.5707963 0"/>
      <geometry><capsule radius="0.022" length="0.04"/></geometry>
    </collision>
  </link>
  <link name="r_gripper"/>
  <joint name="r_gripper_joint" type="fixed">
    <parent link="r_wrist"/>
    <child link="r_gripper"/>
    <origin xyz="0.05775 0 -0.01231" rpy="0 0 0"/>
  </joint>

  <!-- ============================== left leg ============================== -->
  <joint name="LHipYawPitch" type="revolute">
    <parent link="torso"/>
    <child link="l_pelvis"/>
    <origin xyz="0 0.05 -0.085" rpy="0 0 0"/>
    <axis xyz="0 0.7071068 -0.7071068"/>
    <limit lower="-1.145303" upper="0.74081" velocity="4.318" effort="6.844"/>
  </joint>
  <link name="l_pelvis">
    <inertial>
      <origin xyz="-0.00781 -0.01114 0.02661" rpy="0 0 0"/>
      <mass value="0.06981"/>
      <inertia ixx="2.3852e-05" ixy="0" ixz="0" iyy="2.3852e-05" iyz="0" izz="1.8616e-05"/>
    </inertial>
  </link>
  <joint name="LHipRoll" type="revolute">
    <parent link="l_pelvis"/>
    <child link="l_hip"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.379472" upper="0.790477" velocity="4.318" effort="6.844"/>
  </joint>
  <link name="l_hip">
    <inertial>
      <origin xyz="-0.01549 0.00029 -0.00515" rpy="0 0 0"/>
      <mass value="0.14053"/>
      <inertia ixx="3.7475e-05" ixy="0" ixz="0" iyy="4.8014e-05" iyz="0" izz="4.8014e-05"/>
    </inertial>
  </link>
  <joint name="LHipPitch" type="revolute">
    <parent link="l_hip"/>
    <child link="l_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.535889" upper="0.48409" velocity="6.643" effort="4.449"/>
  </joint>
  <link name="l_thigh">
    <inertial>
      <origin xyz="0.00138 0.00221 -0.05373" rpy="0 0 0"/>
      <mass value="0.38968"/>
      <inertia ixx="4.4407e-04" ixy="0" ixz="0" iyy="4.4407e-04" iyz="0" izz="2.3868e-04"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.055" rpy="0 0 0"/>
      <geometry><capsule radius="0.037" length="0.02"/></geometry>
    </collision>
  </link>
  <joint name="LKneePitch" type="revolute">
    <parent link="l_thigh"/>
    <child link="l_tibia"/>
    <origin xyz="0 0 -0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.092346" upper="2.112528" velocity="6.643" effort="4.449"/>
  </joint>
  <link name="l_tibia">
    <inertial>
      <origin xyz="0.00453 0.00225 -0.04936" rpy="0 0 0"/>
      <mass value="0.29142"/>
      <inertia ixx="3.0842e-04" ixy="0" ixz="0" iyy="3.0842e-04" iyz="0" izz="1.3114e-04"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <geometry><capsule radius="0.033" length="0.03"/></geometry>
    </collision>
  </link>
  <joint name="LAnklePitch" type="revolute">
    <parent link="l_tibia"/>
    <child link="l_ankle"/>
    <origin xyz="0 0 -0.1029" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.189516" upper="0.922747" velocity="6.643" effort="4.449"/>
  </joint>
  <link name="l_ankle">
    <inertial>
      <origin xyz="0.00045 0.00029 0.00685" rpy="0 0 0"/>
      <mass value="0.13416"/>
      <inertia ixx="3.5776e-05" ixy="0" ixz="0" iyy="3.5776e-05" iyz="0" izz="3.5776e-05"/>
    </inertial>
  </link>
  <joint name="LAnkleRoll" type="revolute">
    <parent link="l_ankle"/>
    <child link="l_foot"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.39788" upper="0.769001" velocity="4.318" effort="6.844"/>
  </joint>
  <link name="l_foot">
    <inertial>
      <origin xyz="0.02542 0.0033 -0.03239" rpy="0 0 0"/>
      <mass value="0.16184"/>
      <inertia ixx="1.1658e-04" ixy="0" ixz="0" iyy="3.5740e-04" iyz="0" izz="4.4970e-04"/>
    </inertial>
    <collision>
      <origin xyz="0.02 0.005 -0.03769" rpy="0 0 0"/>
      <geometry><box size="0.16 0.088 0.015"/></geometry>
    </collision>
  </link>
  <link name="l_sole"/>
  <joint name="l_sole_joint" type="fixed">
    <parent link="l_foot"/>
    <child link="l_sole"/>
    <origin xyz="0 0 -0.04519" rpy="0 0 0"/>
  </joint>

  <!-- ============================== right leg ============================== -->
  <joint name="RHipYawPitch" type="revolute">
    <parent link="torso"/>
    <child link="r_pelvis"/>
    <origin xyz="0 -0.05 -0.085" rpy="0 0 0"/>
    <axis xyz="0 0.7071068 0.7071068"/>
    <limit lower="-1.145303" upper="0.74081" velocity="4.318" effort="6.844"/>
  </joint>
  <link name="r_pelvis">
    <inertial>
      <origin xyz="-0.00781 0.01114 0.02661" rpy="0 0 0"/>
      <mass value="0.06981"/>
      <inertia ixx="2.3852e-05" ixy="0" ixz="0" iyy="2.3852e-05" iyz="0" izz="1.8616e-05"/>
    </inertial>
  </link>
  <joint name="RHipRoll" type="revolute">
    <parent link="r_pelvis"/>
    <child link="r_hip"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.790477" upper="0.379472" velocity="4.318" effort="6.844"/>
  </joint>
  <link name="r_hip">
    <inertial>
      <origin xyz="-0.01549 -0.00029 -0.00515" rpy="0 0 0"/>
      <mass value="0.14053"/>
      <inertia ixx="3.7475e-05" ixy="0" ixz="0" iyy="4.8014e-05" iyz="0" izz="4.8014e-05"/>
    </inertial>
  </link>
  <joint name="RHipPitch" type="revolute">
    <parent link="r_hip"/>
    <child link="r_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.535889" upper="0.48409" velocity="6.643" effort="4.449"/>
  </joint>
  <link name="r_thigh">
    <inertial>
      <origin xyz="0.00138 -0.00221 -0.05373" rpy="0 0 0"/>
      <mass value="0.38968"/>
      <inertia ixx="4.4407e-04" ixy="0" ixz="0" iyy="4.4407e-04" iyz="0" izz="2.3868e-04"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.055" rpy="0 0 0"/>
      <geometry><capsule radius="0.037" length="0.02"/></geometry>
    </collision>
  </link>
  <joint name="RKneePitch" type="revolute">
    <parent link="r_thigh"/>
    <child link="r_tibia"/>
    <origin xyz="0 0 -0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.103083" upper="2.120198" velocity="6.643" effort="4.449"/>
  </joint>
  <link name="r_tibia">
    <inertial>
      <origin xyz="0.00453 -0.00225 -0.04936" rpy="0 0 0"/>
      <mass value="0.29142"/>
      <inertia ixx="3.0842e-04" ixy="0" ixz="0" iyy="3.0842e-04" iyz="0" izz="1.3114e-04"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <geometry><capsule radius="0.033" length="0.03"/></geometry>
    </collision>
  </link>
  <joint name="RAnklePitch" type="revolute">
    <parent link="r_tibia"/>
    <child link="r_ankle"/>
    <origin xyz="0 0 -0.1029" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.186448" upper="0.932056" velocity="6.643" effort="4.449"/>
  </joint>
  <link name="r_ankle">
    <inertial>
      <origin xyz="0.00045 -0.00029 0.00685" rpy="0 0 0"/>
      <mass value="0.13416"/>
      <inertia ixx="3.5776e-05" ixy="0" ixz="0" iyy="3.5776e-05" iyz="0" izz="3.5776e-05"/>
    </inertial>
  </link>
  <joint name="RAnkleRoll" type="revolute">
    <parent link="r_ankle"/>
    <child link="r_foot"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.768992" upper="0.397935" velocity="4.318" effort="6.844"/>
  </joint>
  <link name="r_foot">
    <inertial>
      <origin xyz="0.02542 -0.0033 -0.03239" rpy="0 0 0"/>
      <mass value="0.16184"/>
      <inertia ixx="1.1658e-04" ixy="0" ixz="0" iyy="3.5740e-04" iyz="0" izz="4.4970e-04"/>
    </inertial>
    <collision>
      <origin xyz="0.02 -0.005 -0.03769" rpy="0 0 0"/>
      <geometry><box size="0.16 0.088 0.015"/></geometry>
    </collision>
  </link>
  <link name="r_sole"/>
  <joint name="r_sole_joint" type="fixed">
    <parent link="r_foot"/>
    <child link="r_sole"/>
    <origin xyz="0 0 -0.04519" rpy="0 0 0"/>
  </joint>

</robot>
