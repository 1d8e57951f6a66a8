"""Writes hrp4_like.urdf (run from anywhere: python3 scenes/robots/hrp4_like.py).

The model's numbers are in the calls below; the URDF's header says which are
HRP-4's and which are guessed. Inertias: uniform boxes and cylinders."""
import os
out=[]
def box_I(m,x,y,z): return (m*(y*y+z*z)/12, m*(x*x+z*z)/12, m*(x*x+y*y)/12)
def cyl_I(m,r,l,axis='z'):
    a=m*(3*r*r+l*l)/12; b=m*r*r/2
    return {'z':(a,a,b),'x':(b,a,a),'y':(a,b,a)}[axis]
def f(v): return "%.6g"%v
def link(name, mass=None, com=(0,0,0), I=None, coll=None):
    s=f'  <link name="{name}">\n'
    if mass:
        s+=f'    <inertial>\n      <origin xyz="{f(com[0])} {f(com[1])} {f(com[2])}" rpy="0 0 0"/>\n      <mass value="{f(mass)}"/>\n'
        s+=f'      <inertia ixx="{I[0]:.4e}" ixy="0" ixz="0" iyy="{I[1]:.4e}" iyz="0" izz="{I[2]:.4e}"/>\n    </inertial>\n'
    for c in (coll or []):
        s+=f'    <collision>\n      <origin xyz="{c[0]}" rpy="{c[1]}"/>\n      <geometry>{c[2]}</geometry>\n    </collision>\n'
    s+='  </link>\n'
    out.append(s)
def joint(name, parent, child, xyz, axis=None, lo=None, hi=None, vel=6.0, eff=150, kind="revolute"):
    s=f'  <joint name="{name}" type="{kind}">\n    <parent link="{parent}"/>\n    <child link="{child}"/>\n    <origin xyz="{xyz}" rpy="0 0 0"/>\n'
    if kind=="revolute":
        s+=f'    <axis xyz="{axis}"/>\n    <limit lower="{lo}" upper="{hi}" velocity="{vel}" effort="{eff}"/>\n'
    s+='  </joint>\n'
    out.append(s)
small=lambda m: (m, (0,0,0), box_I(m,0.06,0.06,0.06))
# pelvis (root)
link("pelvis",7.0,(0,0,0.0),box_I(7.0,0.16,0.22,0.12),[("0 0 0.01","0 0 0",'<box size="0.1 0.2 0.1"/>')])
joint("torso_joint","pelvis","torso","0 0 0.1",kind="fixed")
link("torso",11.0,(-0.01,0,0.16),box_I(11.0,0.18,0.28,0.3),[("-0.01 0 0.17","0 0 0",'<box size="0.18 0.26 0.28"/>')])
joint("HeadYaw","torso","neck","0 0 0.34","0 0 1",-1.5,1.5,eff=20)
link("neck",*small(0.3))
joint("HeadPitch","neck","head","0 0 0","0 1 0",-0.6,0.9,eff=20)
link("head",2.0,(0,0,0.1),box_I(2.0,0.18,0.16,0.2),[("0 0 0.1","0 0 0",'<sphere radius="0.09"/>')])
joint("gaze_joint","head","gaze","0.09 0 0.1",kind="fixed")
link("gaze")
for side,sy in (("L",1),("R",-1)):
    p=side.lower()
    # arm
    joint(f"{side}ShoulderPitch","torso",f"{p}_shoulder",f"0 {0.2*sy:.2f} 0.26","0 1 0",-3.0,1.0,eff=60)
    link(f"{p}_shoulder",*small(0.3))
    lo,hi=(-0.2,1.6) if sy>0 else (-1.6,0.2)
    joint(f"{side}ShoulderRoll",f"{p}_shoulder",f"{p}_upper_arm","0 0 0","1 0 0",lo,hi,eff=60)
    link(f"{p}_upper_arm",1.5,(0,0,-0.12),cyl_I(1.5,0.04,0.24),[("0 0 -0.125","0 0 0",'<capsule radius="0.04" length="0.13"/>')])
    joint(f"{side}ElbowPitch",f"{p}_upper_arm",f"{p}_forearm","0 0 -0.25","0 1 0",-2.4,0.0,eff=40)
    link(f"{p}_forearm",1.0,(0,0,-0.12),cyl_I(1.0,0.035,0.24),[("0 0 -0.13","0 0 0",'<capsule radius="0.035" length="0.14"/>')])
    joint(f"{p}_gripper_joint",f"{p}_forearm",f"{p}_gripper","0 0 -0.27",kind="fixed")
    link(f"{p}_gripper")
    # leg
    joint(f"{side}HipYaw","pelvis",f"{p}_hip_yaw",f"0 {0.08*sy:.2f} -0.08","0 0 1",-0.7,0.7)
    link(f"{p}_hip_yaw",*small(0.3))
    lo,hi=(-0.45,0.6) if sy>0 else (-0.6,0.45)
    joint(f"{side}HipRoll",f"{p}_hip_yaw",f"{p}_hip_roll","0 0 0","1 0 0",lo,hi)
    link(f"{p}_hip_roll",*small(0.5))
    joint(f"{side}HipPitch",f"{p}_hip_roll",f"{p}_thigh","0 0 0","0 1 0",-2.0,0.7)
    link(f"{p}_thigh",3.5,(0,0,-0.14),cyl_I(3.5,0.06,0.3),[("0 0 -0.17","0 0 0",'<capsule radius="0.055" length="0.1"/>')])
    joint(f"{side}KneePitch",f"{p}_thigh",f"{p}_shin","0 0 -0.3","0 1 0",0.0,2.5)
    link(f"{p}_shin",2.5,(0,0,-0.13),cyl_I(2.5,0.05,0.3),[("0 0 -0.15","0 0 0",'<capsule radius="0.045" length="0.13"/>')])
    joint(f"{side}AnklePitch",f"{p}_shin",f"{p}_ankle","0 0 -0.3","0 1 0",-1.5,1.0)
    link(f"{p}_ankle",*small(0.3))
    lo,hi=(-0.6,0.6)
    joint(f"{side}AnkleRoll",f"{p}_ankle",f"{p}_foot","0 0 0","1 0 0",lo,hi)
    link(f"{p}_foot",1.2,(0.02,0,-0.06),box_I(1.2,0.23,0.13,0.06),[("0.02 0 -0.08","0 0 0",'<box size="0.23 0.13 0.02"/>')])
    joint(f"{p}_sole_joint",f"{p}_foot",f"{p}_sole","0 0 -0.09",kind="fixed")
    link(f"{p}_sole")
hdr='''<?xml version="1.0"?>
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
'''
here = os.path.dirname(os.path.abspath(__file__))
with open(os.path.join(here, "hrp4_like.urdf"), "w") as f:
    f.write(hdr + "".join(out) + "</robot>\n")
