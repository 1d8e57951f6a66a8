#!/usr/bin/env python3
"""Cross-checks Gantry's collision verdicts against coal (hpp-fcl, through
Pinocchio) on published robots with mesh collision geometry.

For each robot of `example-robot-data` listed below, a 0.3 m box is put in
its workspace; for N random configurations both libraries decide whether any
collision shape of the robot touches the box. Verdicts may differ only when
the two shapes are within `--margin` of touching (coal's exact distance),
where single-precision arithmetic (parry runs in f32) can tip them.

Usage: coal_collision_reference.py GANTRY_EXE [--samples N] [--margin M]
Prints one line per robot and a JSON summary; exits 1 on a disagreement
beyond the margin, 2 if Pinocchio or coal is missing.
"""
import argparse
import json
import math
import os
import subprocess
import sys
import tempfile

try:
    import coal
    import numpy as np
    import pinocchio as pin
except ImportError as e:  # pragma: no cover
    print(f"pinocchio/coal is not installed ({e}); pip install pin example-robot-data", file=sys.stderr)
    sys.exit(2)

ROBOTS = [
    ("panda_description/urdf/panda.urdf", [0.45, 0.0, 0.45]),
    ("ur_description/urdf/ur5_robot.urdf", [0.45, 0.1, 0.3]),
    ("z1_description/urdf/z1.urdf", [0.3, 0.0, 0.3]),
    ("xarm_description/urdf/xarm7.urdf", [0.4, 0.0, 0.35]),
    ("so_arm_description/urdf/so100.urdf", [0.0, -0.3, 0.25]),
    ("talos_data/robots/talos_left_arm.urdf", [0.3, 0.45, 0.0]),
]
BOX = 0.3


def share_root():
    for base in sys.path:
        share = os.path.join(base, "cmeel.prefix", "share")
        if os.path.isdir(os.path.join(share, "example-robot-data")):
            return share
    print("example-robot-data is not installed: pip install example-robot-data", file=sys.stderr)
    sys.exit(2)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("gantry")
    parser.add_argument("--samples", type=int, default=400)
    parser.add_argument("--margin", type=float, default=1e-3)
    args = parser.parse_args()
    pin.seed(5)
    share = share_root()
    total, failures, near = 0, [], 0
    for relative, centre in ROBOTS:
        urdf = os.path.join(share, "example-robot-data", "robots", relative)
        model, cmodel = pin.buildModelsFromUrdf(urdf, package_dirs=[share], geometry_types=pin.GeometryType.COLLISION)[:2]
        data, cdata = model.createData(), cmodel.createData()
        box = coal.Box(BOX, BOX, BOX)
        box_pose = coal.Transform3s(np.eye(3), np.array(centre))
        joints = {model.names[j]: (model.joints[j].idx_q, model.joints[j].nq) for j in range(1, model.njoints)}
        with tempfile.TemporaryDirectory() as folder:
            scene = os.path.join(folder, "scene.toml")
            with open(scene, "w") as f:
                f.write(f'[[robot]]\nname = "r"\nurdf = "{urdf}"\n\n[[obstacle]]\nname = "reference_box"\n'
                        f'shape = {{ type = "box", size = [{BOX}, {BOX}, {BOX}] }}\nposition = {list(centre)}\n')
            configurations, expected, gaps = [], [], []
            for _ in range(args.samples):
                q = pin.randomConfiguration(model, np.maximum(model.lowerPositionLimit, -math.pi),
                                            np.minimum(model.upperPositionLimit, math.pi))
                pin.framesForwardKinematics(model, data, q)
                pin.updateGeometryPlacements(model, data, cmodel, cdata, q)
                hit, gap = False, math.inf
                for k, g in enumerate(cmodel.geometryObjects):
                    placement = cdata.oMg[k]
                    pose = coal.Transform3s(placement.rotation, placement.translation)
                    result = coal.DistanceResult()
                    gap = min(gap, coal.distance(g.geometry, pose, box, box_pose, coal.DistanceRequest(), result))
                    collision = coal.CollisionResult()
                    hit |= coal.collide(g.geometry, pose, box, box_pose, coal.CollisionRequest(), collision) > 0
                qmap = {name: float(math.atan2(q[i + 1], q[i]) if nq == 2 else q[i]) for name, (i, nq) in joints.items()}
                configurations.append(json.dumps({"op": "collide", "q": qmap}))
                expected.append(hit)
                gaps.append(gap)
            answers = subprocess.run([args.gantry, "query", scene], input="\n".join(configurations) + "\n",
                                     capture_output=True, text=True, check=True).stdout.splitlines()
        disagree = 0
        for answer, hit, gap in zip(answers, expected, gaps):
            reply = json.loads(answer)
            if "error" in reply:
                raise SystemExit(f"{relative}: {reply['error']}")
            ours = any(pair[1] == "reference_box" for pair in reply["pairs"])
            if ours != hit:
                if abs(gap) <= args.margin:
                    near += 1
                else:
                    disagree += 1
        total += len(answers)
        hits = sum(expected)
        print(f"{'ok  ' if disagree == 0 else 'FAIL'} {relative}: {len(answers)} configurations, "
              f"{hits} in contact, {disagree} disagreements beyond {args.margin} m")
        if disagree:
            failures.append(relative)
    print(json.dumps({"configurations": total, "near_contact_differences": near, "disagree": failures}))
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
