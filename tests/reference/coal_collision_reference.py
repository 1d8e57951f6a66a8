#!/usr/bin/env python3
"""Cross-checks Gantry's collision verdicts against coal (hpp-fcl, through
Pinocchio) on published robots with mesh collision geometry.

For each robot of `example-robot-data` listed below, a 0.3 m box is put in
its workspace; for N random configurations both libraries decide whether any
collision shape of the robot touches the box, and measure the robot's
minimum distance to it. Verdicts may differ only when the two shapes are
within `--margin` of touching (coal's exact distance), where
single-precision arithmetic (parry runs in f32) can tip them; distances of
separated configurations must agree to `--distance-tolerance`. Self-collision
is compared too: the pairs of links, not joined by one joint, whose shapes
touch (again up to `--margin`).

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
import xml.etree.ElementTree as ElementTree

try:
    import coal
    import numpy as np
    import pinocchio as pin
except ImportError as e:  # pragma: no cover
    print(f"pinocchio/coal is not installed ({e}); pip install pin example-robot-data", file=sys.stderr)
    sys.exit(2)

# (URDF, box centre, distance tolerance or None for --distance-tolerance).
# Z1's collision shapes are cylinders, the others meshes (and one cylinder on
# the Talos wrist): both go through Gantry's f64 GJK.
ROBOTS = [
    ("panda_description/urdf/panda.urdf", [0.45, 0.0, 0.45], None),
    ("ur_description/urdf/ur5_robot.urdf", [0.45, 0.1, 0.3], None),
    ("z1_description/urdf/z1.urdf", [0.3, 0.0, 0.3], None),
    ("xarm_description/urdf/xarm7.urdf", [0.4, 0.0, 0.35], None),
    ("so_arm_description/urdf/so100.urdf", [0.0, -0.3, 0.25], None),
    ("talos_data/robots/talos_left_arm.urdf", [0.3, 0.45, 0.0], None),
    # Gantry's own 15k-triangle benchmark arm (a path from the repository).
    ("/scenes/robots/lwr4_mesh.urdf", [0.45, 0.0, 0.6], None),
]
REPOSITORY = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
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
    parser.add_argument("--distance-tolerance", type=float, default=1e-4)
    args = parser.parse_args()
    pin.seed(5)
    share = share_root()
    total, failures, near, worst_distance = 0, [], 0, 0.0
    for relative, centre, own_tolerance in ROBOTS:
        tolerance = own_tolerance or args.distance_tolerance
        if relative.startswith("/"):
            urdf = REPOSITORY + relative
        else:
            urdf = os.path.join(share, "example-robot-data", "robots", relative)
        model, cmodel = pin.buildModelsFromUrdf(urdf, package_dirs=[share, os.path.dirname(urdf)], geometry_types=pin.GeometryType.COLLISION)[:2]
        data, cdata = model.createData(), cmodel.createData()
        # Link of each geometry, and the links joined by one joint (skipped).
        parent = {j.find("child").get("link"): j.find("parent").get("link")
                  for j in ElementTree.parse(urdf).getroot().findall("joint")}
        link_of = [model.frames[g.parentFrame].name for g in cmodel.geometryObjects]
        geometry_pairs = [(a, b) for a in range(len(link_of)) for b in range(a + 1, len(link_of))
                          if link_of[a] != link_of[b] and parent.get(link_of[a]) != link_of[b]
                          and parent.get(link_of[b]) != link_of[a]]
        box = coal.Box(BOX, BOX, BOX)
        box_pose = coal.Transform3s(np.eye(3), np.array(centre))
        joints = {model.names[j]: (model.joints[j].idx_q, model.joints[j].nq) for j in range(1, model.njoints)}
        with tempfile.TemporaryDirectory() as folder:
            scene = os.path.join(folder, "scene.toml")
            with open(scene, "w") as f:
                f.write(f'[[robot]]\nname = "r"\nurdf = "{urdf}"\n\n[[obstacle]]\nname = "reference_box"\n'
                        f'shape = {{ type = "box", size = [{BOX}, {BOX}, {BOX}] }}\nposition = {list(centre)}\n')
            configurations, expected, gaps, self_expected, self_poses = [], [], [], [], []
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
                poses = [coal.Transform3s(cdata.oMg[k].rotation, cdata.oMg[k].translation)
                         for k in range(len(link_of))]
                touching = set()
                for a, b in geometry_pairs:
                    if coal.collide(cmodel.geometryObjects[a].geometry, poses[a], cmodel.geometryObjects[b].geometry,
                                    poses[b], coal.CollisionRequest(), coal.CollisionResult()) > 0:
                        touching.add(frozenset((link_of[a], link_of[b])))
                self_expected.append(touching)
                self_poses.append(poses)
                qmap = {name: float(math.atan2(q[i + 1], q[i]) if nq == 2 else q[i]) for name, (i, nq) in joints.items()}
                configurations.append(json.dumps({"op": "collide", "q": qmap}))
                configurations.append(json.dumps({"op": "distance", "q": qmap}))
                expected.append(hit)
                gaps.append(gap)
            answers = subprocess.run([args.gantry, "query", scene], input="\n".join(configurations) + "\n",
                                     capture_output=True, text=True, check=True).stdout.splitlines()
        disagree, distance_error, self_pairs = 0, 0.0, 0
        for collide, distance, hit, gap, touching, poses in zip(answers[::2], answers[1::2], expected, gaps,
                                                                self_expected, self_poses):
            reply, measured = json.loads(collide), json.loads(distance)
            for r in (reply, measured):
                if "error" in r:
                    raise SystemExit(f"{relative}: {r['error']}")
            if gap > args.margin:
                error = abs(measured["distance"] - gap)
                distance_error = max(distance_error, error)
                if error > tolerance:
                    disagree += 1
            ours_self = {frozenset(pair) for pair in reply["pairs"] if "reference_box" not in pair}
            self_pairs += len(touching)
            for pair in ours_self ^ touching:
                # A difference counts only if the closest geometries are
                # farther apart than the margin.
                a_link, b_link = tuple(pair)
                nearest = min(coal.distance(cmodel.geometryObjects[a].geometry, poses[a],
                                            cmodel.geometryObjects[b].geometry, poses[b],
                                            coal.DistanceRequest(), coal.DistanceResult())
                              for a, b in geometry_pairs if {link_of[a], link_of[b]} == {a_link, b_link})
                if abs(nearest) <= args.margin:
                    near += 1
                else:
                    disagree += 1
                    print(f"  self-collision {sorted(pair)}: gantry {pair in ours_self}, coal {pair in touching}"
                          f" (coal distance {nearest:.2e} m)")
            ours = any(pair[1] == "reference_box" for pair in reply["pairs"])
            if ours != hit:
                if abs(gap) <= args.margin:
                    near += 1
                else:
                    disagree += 1
        total += len(expected)
        worst_distance = max(worst_distance, distance_error)
        hits = sum(expected)
        print(f"{'ok  ' if disagree == 0 else 'FAIL'} {relative}: {len(expected)} configurations, "
              f"{hits} in contact with the box, {self_pairs} touching link pairs, {disagree} disagreements (verdicts beyond {args.margin} m, "
              f"distances beyond {tolerance} m); worst distance difference {distance_error:.1e} m")
        if disagree:
            failures.append(relative)
    print(json.dumps({"configurations": total, "near_contact_differences": near,
                      "worst_distance_difference": worst_distance, "disagree": failures}))
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
