#!/usr/bin/env python3
"""Re-checks a recorded humanoid walk on stairs, outside Gantry.

From a `gantry run --record` file and its scene (TOML), with Pinocchio for
the kinematics and dynamics of the same URDF and the scene's boxes as the
true terrain (nothing from Gantry's own verifier):

- every sole on a surface (its four corners within the contact height of
  the ground or of a box's top) lies wholly on one surface: all four
  corners over the same top, inside its footprint;
- no sole is half down (some corners on a surface, others above it);
- the ZMP of the recorded motion (RNEA on central differences of the base
  pose and the joints, the base wrench less the scene's `[[push]]`es —
  each acting over the steps that start in [at, at + duration), counted
  over the two steps the differences span — taken to the contacts' mean
  height) lies inside the convex hull of the corners down; a step with no
  sole down is airborne;
- at the end, the `[[task_check]]` link is within its tolerance of its
  point.

Usage: stairs_recheck.py GANTRY_EXE SCENE [--seed N] [--record FILE]
Runs the scene (or, with --record, checks that record of it), prints one
line per failure kind and a JSON summary; exits 1 when a check fails, 2
when Pinocchio is missing.
"""
import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import tomllib
import xml.etree.ElementTree as ET

try:
    import numpy as np
    import pinocchio as pin
except ImportError as e:  # pragma: no cover
    print(f"pinocchio is not installed ({e}); pip install pin", file=sys.stderr)
    sys.exit(2)


def sole_corners(urdf, link):
    """The bottom face of `link`'s collision box, in the link frame."""
    for node in ET.parse(urdf).getroot().iter("link"):
        if node.get("name") != link:
            continue
        for collision in node.iter("collision"):
            box = collision.find("geometry/box")
            if box is None:
                continue
            origin = collision.find("origin")
            xyz = [float(v) for v in (origin.get("xyz", "0 0 0").split() if origin is not None else [0, 0, 0])]
            rpy = origin.get("rpy", "0 0 0").split() if origin is not None else ["0", "0", "0"]
            if any(abs(float(a)) > 1e-12 for a in rpy):
                sys.exit(f"{urdf}: the collision box of `{link}` is turned; this check takes upright soles")
            sx, sy, sz = (float(v) for v in box.get("size").split())
            return [np.array([xyz[0] + a * sx / 2, xyz[1] + b * sy / 2, xyz[2] - sz / 2])
                    for a, b in ((1, 1), (-1, 1), (-1, -1), (1, -1))]
    sys.exit(f"{urdf}: `{link}` has no collision box")


def surfaces(scene):
    """The ground and every upright box's top: (name, height, x range, y range)."""
    out = [("ground", 0.0, (-math.inf, math.inf), (-math.inf, math.inf))]
    for o in scene.get("obstacle", []):
        shape = o["shape"]
        if shape["type"] != "box":
            continue
        if any(abs(a) > 1e-12 for a in o.get("rpy", [0, 0, 0])) or "quaternion" in o:
            continue
        (x, y, z), (sx, sy, sz) = o["position"], shape["size"]
        out.append((o["name"], z + sz / 2, (x - sx / 2, x + sx / 2), (y - sy / 2, y + sy / 2)))
    return out


def resting(tops, p, contact):
    """The highest surface under `p` that it rests on (at most `contact`
    over its top, or pressed at most 1 cm in), if any."""
    best = None
    for k, (_, h, (x0, x1), (y0, y1)) in enumerate(tops):
        if x0 - 1e-9 <= p[0] <= x1 + 1e-9 and y0 - 1e-9 <= p[1] <= y1 + 1e-9 and -0.01 <= p[2] - h <= contact:
            if best is None or h > tops[best][1]:
                best = k
    return best


def hull_margin(points, p):
    """Signed distance of `p` inside the convex hull of `points` (2-D)."""
    pts = sorted(set((round(a, 12), round(b, 12)) for a, b in points))
    if len(pts) < 3:
        return -math.inf

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for q in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], q) <= 0:
            lower.pop()
        lower.append(q)
    for q in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], q) <= 0:
            upper.pop()
        upper.append(q)
    hull = lower[:-1] + upper[:-1]
    margin = math.inf
    for i in range(len(hull)):
        a, b = np.array(hull[i]), np.array(hull[(i + 1) % len(hull)])
        edge = b - a
        normal = np.array([-edge[1], edge[0]]) / np.linalg.norm(edge)  # inward (counter-clockwise hull)
        margin = min(margin, float(normal @ (np.array(p) - a)))
    return margin


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("gantry")
    ap.add_argument("scene")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--record")
    args = ap.parse_args()
    with open(args.scene, "rb") as f:
        scene = tomllib.load(f)
    record = args.record
    if record is None:
        record = os.path.join(tempfile.mkdtemp(), "run.jsonl")
        run = subprocess.run([args.gantry, "run", args.scene, "--seed", str(args.seed), "--record", record,
                              "--quiet"], capture_output=True, text=True)
        if not os.path.exists(record):
            sys.exit(f"gantry wrote no record:\n{run.stdout}\n{run.stderr}")
    lines = [json.loads(line) for line in open(record)]
    header, samples = lines[0], lines[1:]
    (robot,) = scene["robot"]
    urdf = os.path.join(os.path.dirname(args.scene), robot["urdf"])
    model = pin.buildModelFromUrdf(urdf, pin.JointModelFreeFlyer())
    data = model.createData()
    names = header["robots"][0]["joints"]
    # Gantry's joint order to Pinocchio's q and v slots.
    slots = [(model.joints[model.getJointId(n)].idx_q, model.joints[model.getJointId(n)].idx_v) for n in names]
    (check,) = scene["balance_check"]
    contact = check.get("contact_height", 1e-3)
    feet = [(model.getFrameId(link), sole_corners(urdf, link)) for link in check["feet"]]
    tops = surfaces(scene)
    pushes = [(model.getFrameId(p["link"]), np.array(p.get("point", [0, 0, 0]), dtype=float),
               np.array(p["force"], dtype=float), p["at"], p.get("duration", 0.1))
              for p in scene.get("push", [])]

    def acts(push, t):
        return push[3] <= t + 1e-9 < push[3] + push[4]

    gravity = scene.get("simulation", {}).get("gravity", [0, 0, -9.81])
    model.gravity.linear = np.array(gravity)

    def configuration(s):
        q = pin.neutral(model)
        q[:7] = s["robots"][0]["base"]
        for (iq, _), value in zip(slots, s["robots"][0]["q"]):
            q[iq] = value
        return q

    qs = [configuration(s) for s in samples]
    ts = [s["t"] for s in samples]
    counts = {"steps": 0, "off_surface": 0, "half_down": 0, "outside": 0, "airborne": 0}
    least, worst_at, first = math.inf, None, {}
    for k in range(1, len(qs) - 1):
        h0, h1 = ts[k] - ts[k - 1], ts[k + 1] - ts[k]
        if not (h0 > 0 and h1 > 0):
            continue
        # Velocity and acceleration in Pinocchio's tangent space at q_k.
        d0 = pin.difference(model, qs[k - 1], qs[k]) / h0
        d1 = pin.difference(model, qs[k], qs[k + 1]) / h1
        v = (d0 + d1) / 2
        a = (d1 - d0) * 2 / (h0 + h1)
        q = qs[k]
        tau = pin.rnea(model, data, q, v, a).copy()
        pin.framesForwardKinematics(model, data, q)
        counts["steps"] += 1
        down, heights = [], []
        off = half = False
        for frame, corners in feet:
            placement = data.oMf[frame]
            world = [placement.act(c) for c in corners]
            on = [resting(tops, c, contact) for c in world]
            if all(s is None for s in on):
                continue
            if any(s is None for s in on):
                half = True
            if len({s for s in on if s is not None}) > 1:
                off = True
            for c, s in zip(world, on):
                if s is not None:
                    down.append(c[:2])
                    heights.append(tops[s][1])
        t = ts[k]
        for name, failed in (("off_surface", off), ("half_down", half)):
            if failed:
                counts[name] += 1
                first.setdefault(name, t)
        # The base wrench (what the contacts exert), in the world, at the
        # base origin.
        base = data.oMi[1]
        force = base.rotation @ tau[:3]
        moment = base.rotation @ tau[3:6]
        # Less what the pushes give.
        for push in pushes:
            share = (acts(push, ts[k - 1]) + acts(push, t)) / 2
            if share:
                at = data.oMf[push[0]].act(push[1])
                force = force - share * push[2]
                moment = moment - share * np.cross(at - base.translation, push[2])
        if len(down) < 3 or force[2] <= 0:
            counts["airborne"] += 1
            first.setdefault("airborne", t)
            continue
        o = base.translation
        dz = o[2] - sum(heights) / len(heights)
        zmp = (o[0] - (moment[1] + dz * force[0]) / force[2], o[1] + (moment[0] - dz * force[1]) / force[2])
        margin = hull_margin(down, zmp)
        if margin < least:
            least, worst_at = margin, t
        if margin < 0:
            counts["outside"] += 1
            first.setdefault("outside", t)
    # The task check's link at the end.
    goal = {}
    for task in scene.get("task_check", []):
        if "point" not in task:
            continue
        frame = model.getFrameId(task["link"])
        pin.framesForwardKinematics(model, data, qs[-1])
        distance = float(np.linalg.norm(data.oMf[frame].translation - np.array(task["point"])))
        goal = {"link": task["link"], "distance_m": distance, "tolerance_m": task["tolerance"]}
    passed = (counts["steps"] > 0 and counts["off_surface"] == 0 and counts["half_down"] == 0
              and counts["outside"] == 0 and counts["airborne"] == 0
              and (not goal or goal["distance_m"] <= goal["tolerance_m"]))
    for name, t in sorted(first.items(), key=lambda x: x[1]):
        print(f"{name}: {counts[name]} steps, first at t = {t:.2f} s")
    summary = dict(counts, min_zmp_margin_m=least, worst_at_s=worst_at, goal=goal, passed=passed)
    print(json.dumps(summary))
    sys.exit(0 if passed else 1)


if __name__ == "__main__":
    main()
