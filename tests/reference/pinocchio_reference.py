#!/usr/bin/env python3
"""Cross-checks `gantry query` against Pinocchio on published robot URDFs.

For every URDF of the `example-robot-data` package (arms, hands, legged
robots and humanoids, with meshes; loaded with a fixed base, or with
`--floating-base` a free-flyer base at a random pose), draws random
configurations, velocities and accelerations and compares, joint by joint
and frame by frame, Gantry's answers with Pinocchio's: forward kinematics and
world-aligned frame Jacobians of every link, the centre of mass, inverse
dynamics (RNEA, with gravity) and the mass matrix (CRBA).

A free base's velocity is Pinocchio's free-flyer v = (Rᵀ ṗ, Rᵀ ω) in the
base frame, and Gantry's (ṗ, ω) in the world: v_pin = T v_gantry with
T = diag(Rᵀ, Rᵀ), so J_gantry = J_pin T, B_gantry = Tᵀ B_pin T,
τ_gantry = Tᵀ τ_pin, and a_pin = T a_gantry + (−ω_b × Rᵀ ṗ, 0).

Usage: pinocchio_reference.py GANTRY_EXE [--samples N] [--tolerance T] [--floating-base] [--only SUBSTRING]
Prints one line per robot and a JSON summary; exits 1 if any loaded robot
disagrees by more than the tolerance, 2 if Pinocchio is missing.
"""
import argparse
import glob
import json
import math
import os
import subprocess
import sys

try:
    import numpy as np
    import pinocchio as pin
except ImportError as e:  # pragma: no cover
    print(f"pinocchio is not installed ({e}); pip install pin example-robot-data", file=sys.stderr)
    sys.exit(2)


def robots_root():
    """The robots folder the `example-robot-data` wheel installs (a cmeel
    prefix beside site-packages)."""
    for base in sys.path:
        root = os.path.join(base, "cmeel.prefix", "share", "example-robot-data", "robots")
        if os.path.isdir(root):
            return root
    print("example-robot-data is not installed: pip install example-robot-data", file=sys.stderr)
    sys.exit(2)


class Gantry:
    """A `gantry query --urdf FILE` process."""

    def __init__(self, exe, urdf, floating):
        flags = ["--floating-base"] if floating else []
        self.proc = subprocess.Popen([exe, "query", "--urdf", urdf] + flags, stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def ask(self, request):
        self.proc.stdin.write(json.dumps(request) + "\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(self.proc.stderr.read().strip().splitlines()[-1:])
        return json.loads(line)

    def close(self):
        self.proc.stdin.close()
        self.proc.wait()


BASE = ["base_vx", "base_vy", "base_vz", "base_wx", "base_wy", "base_wz"]


def compare(exe, urdf, samples, rng, floating):
    model = pin.buildModelFromUrdf(urdf, pin.JointModelFreeFlyer()) if floating else pin.buildModelFromUrdf(urdf)
    data = model.createData()
    first = 2 if floating else 1
    # Actuated joints by name: (q index, nq, v index).
    joints = {model.names[j]: (model.joints[j].idx_q, model.joints[j].nq, model.joints[j].idx_v)
              for j in range(first, model.njoints)}
    for k, name in enumerate(BASE if floating else []):
        joints[name] = (None, 1, k)
    links = sorted({f.name for f in model.frames if f.type == pin.FrameType.BODY})
    gantry = Gantry(exe, urdf, floating)
    worst = {"fk": 0.0, "jacobian": 0.0, "com": 0.0, "rnea": 0.0, "mass_matrix": 0.0}
    try:
        for _ in range(samples):
            lower = np.maximum(model.lowerPositionLimit, -math.pi)
            upper = np.minimum(model.upperPositionLimit, math.pi)
            if floating:
                lower[:3], upper[:3] = -1.0, 1.0
            q = pin.randomConfiguration(model, lower, upper)
            v = rng.uniform(-1, 1, model.nv)  # Gantry's velocity variables
            a = rng.uniform(-1, 1, model.nv)
            qmap, vmap, amap = {}, {}, {}
            for name, (iq, nq, iv) in joints.items():
                if iq is not None:
                    qmap[name] = float(math.atan2(q[iq + 1], q[iq]) if nq == 2 else q[iq])
                vmap[name], amap[name] = float(v[iv]), float(a[iv])
            request = {"q": qmap}
            T = np.eye(model.nv)
            v_pin, a_pin = v.copy(), a.copy()
            if floating:
                request["base"] = [float(x) for x in q[:7]]
                R = pin.XYZQUATToSE3(q[:7]).rotation
                T[:3, :3] = T[3:6, 3:6] = R.T
                v_pin, a_pin = T @ v, T @ a
                a_pin[:3] -= np.cross(R.T @ v[3:6], R.T @ v[:3])
            pin.forwardKinematics(model, data, q)
            pin.updateFramePlacements(model, data)
            pin.computeJointJacobians(model, data, q)
            for link in links:
                answer = gantry.ask({**request, "op": "fk", "frame": link})
                if "error" in answer:
                    raise RuntimeError(answer["error"])
                fid = model.getFrameId(link, pin.FrameType.BODY)
                placement = data.oMf[fid]
                worst["fk"] = max(worst["fk"], np.abs(np.array(answer["position"]) - placement.translation).max(),
                                  np.abs(np.array(answer["rotation"]) - placement.rotation).max())
                reference = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED) @ T
                ours = np.array(answer["jacobian"])
                for column, name in enumerate(answer["joints"]):
                    worst["jacobian"] = max(worst["jacobian"], np.abs(ours[:, column] - reference[:, joints[name][2]]).max())
            com = gantry.ask({**request, "op": "com"})
            # Pinocchio leaves the fixed base's own inertia (on its universe
            # joint) out of the centre of mass; Gantry counts the whole robot.
            moving = pin.computeTotalMass(model)
            base = model.inertias[0]
            whole = (moving * pin.centerOfMass(model, data, q) + base.mass * base.lever) / (moving + base.mass)
            worst["com"] = max(worst["com"], np.abs(np.array(com["com"]) - whole).max())
            tau = gantry.ask({**request, "op": "rnea", "v": vmap, "a": amap})["tau"]
            reference = T.T @ pin.rnea(model, data, q, v_pin, a_pin)
            worst["rnea"] = max([worst["rnea"]] + [abs(tau[n] - reference[joints[n][2]]) for n in tau])
            mass = gantry.ask({**request, "op": "mass_matrix"})
            reference = pin.crba(model, data, q)
            reference = T.T @ (np.triu(reference) + np.triu(reference, 1).T) @ T
            index = [joints[n][2] for n in mass["joints"]]
            worst["mass_matrix"] = max(worst["mass_matrix"],
                                       np.abs(np.array(mass["B"]) - reference[np.ix_(index, index)]).max())
    finally:
        gantry.close()
    return model.nv, len(links), worst


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("gantry")
    parser.add_argument("--samples", type=int, default=5)
    parser.add_argument("--tolerance", type=float, default=1e-9)
    parser.add_argument("--floating-base", action="store_true", help="give every robot a free-flyer base")
    parser.add_argument("--only", default="", help="only URDFs whose path contains this")
    args = parser.parse_args()
    rng = np.random.default_rng(7)
    np.random.seed(7)
    pin.seed(7)
    root = robots_root()
    results, skipped, failed = [], [], []
    for urdf in sorted(glob.glob(os.path.join(root, "*", "*", "*.urdf"))):
        name = os.path.relpath(urdf, root)
        if args.only not in name:
            continue
        check = subprocess.run([args.gantry, "query", "--urdf", urdf], input="", capture_output=True, text=True)
        if check.returncode != 0:
            skipped.append((name, check.stderr.strip().splitlines()[-1] if check.stderr else "refused"))
            continue
        try:
            if pin.buildModelFromUrdf(urdf).nv == 0:
                skipped.append((name, "no actuated joints"))
                continue
        except Exception as e:  # Pinocchio's own parser refuses some files.
            skipped.append((name, f"pinocchio: {str(e).splitlines()[0]}"))
            continue
        nv, nframes, worst = compare(args.gantry, urdf, args.samples, rng, args.floating_base)
        ok = max(worst.values()) <= args.tolerance
        (results if ok else failed).append(name)
        print(f"{'ok  ' if ok else 'FAIL'} {name}: {nv} velocity variables, {nframes} links, worst "
              + ", ".join(f"{k} {v:.1e}" for k, v in worst.items()))
    for name, why in skipped:
        print(f"skip {name}: {why}")
    print(json.dumps({"agree": len(results), "disagree": failed, "skipped": len(skipped),
                      "tolerance": args.tolerance}))
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
