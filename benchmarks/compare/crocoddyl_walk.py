"""Crocoddyl's own Talos biped walk (its example `bipedal_walk_ubound.py`: `SimpleBipedGaitProblem` on
example-robot-data's `talos_legs`, 4 walking problems of 2 steps, step length 0.6 m — footholds 0.30 m
apart —, step height 0.1 m, 0.03 s knots, 35 step knots, 10 support knots, BoxFDDP, 100 iterations),
its solver output written as plain JSON for `safemotion.interop.crocoddyl` (our environment has no
Crocoddyl).

Run in its own environment (`python -m venv /work/venv-croc && /work/venv-croc/bin/pip install crocoddyl
"pin==4.0.0" scipy example-robot-data`: Crocoddyl's Pinocchio pin conflicts with ours):
    /work/venv-croc/bin/python benchmarks/compare/crocoddyl_walk.py OUT.json [--problems N] [--speed S]
`--problems N`: the first N of the example's 4 walking problems (default 4); `--speed S`: every knot's
time step × 1/S (S = 1.68: the faster variant, 0.37 m/s). Output: the knots' times (s), the leg joints'
angles at every knot (by name), the free flyer, each running knot's contact frames and acceleration `a`
(its forward dynamics: base then joints, as Pinocchio's v, from the final xs and us), the soles' world
placements at every knot (Crocoddyl's Pinocchio), `us`, the torque limits the example used (halved: its
control bounds), and the robot it planned for (`robot`: a description whose URDF, `talos_legs.urdf`, is
written beside OUT — example-robot-data's `talos_legs` has no upper body, 48.7 kg where Talos weighs 90.3,
so verifying the walk on our bundled Talos would judge another robot).
Impulse knots (dt = 0, the velocity jump at touch-down) are dropped — their q equals the next knot's —, the
knot they happen at kept (`impulses`, with the velocity before the jump). The example's problems end on an
impulse model as their terminal one, which is never applied: the next problem starts from the state
before it.
"""

from __future__ import annotations

import argparse
import json
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import crocoddyl
import example_robot_data
import numpy as np
import pinocchio
from crocoddyl.utils.biped import SimpleBipedGaitProblem

FEET = {"right": "right_sole_link", "left": "left_sole_link"}
LEGS = [f"leg_{side}_{i}_joint" for side in ("right", "left") for i in range(1, 7)]
SOLE = {"x": [-0.10, 0.10], "y": [-0.065, 0.065]}  # Talos's sole rectangle (safemotion's registry)


def legs_only_urdf(dst: Path) -> None:
    """example-robot-data's talos_reduced.urdf without torso_1_joint's subtree: the robot `talos_legs` is
    (its loader keeps the joints before torso_1_joint and their bodies only: 48.7 kg, not Talos's 90.3)."""
    src = Path(example_robot_data.getModelPath("talos_data/robots/talos_reduced.urdf")) / (
        "talos_data/robots/talos_reduced.urdf"
    )
    tree = ET.parse(src)
    root = tree.getroot()
    children: dict = {}
    for j in root.findall("joint"):
        children.setdefault(j.find("parent").get("link"), []).append(j.find("child").get("link"))
    drop, stack = set(), ["torso_1_link"]
    while stack:
        link = stack.pop()
        drop.add(link)
        stack += children.get(link, [])
    for j in root.findall("joint"):
        if j.find("child").get("link") in drop:
            root.remove(j)
    for element in list(root):
        if (element.tag == "link" and element.get("name") in drop) or element.tag not in (
            "link",
            "joint",
            "material",
        ):
            root.remove(element)
    tree.write(dst)


def robot_description(urdf: str) -> dict:
    """The robot Crocoddyl planned for, as a safemotion robot description: talos_legs' URDF, Talos's legs
    and soles, the example's friction coefficient (0.7), Talos's self-collision radius."""
    return {
        "urdf": urdf,
        "leg_joints": LEGS,
        "soles": {foot: {"frame": frame, **SOLE} for foot, frame in FEET.items()},
        "mu": 0.7,
        "collision_radius": 0.37,
    }


def solve(problems: int, speed: float):
    talos_legs = example_robot_data.load("talos_legs")
    talos_legs.model.effortLimit = talos_legs.model.effortLimit * 0.5  # as the example
    model = talos_legs.model
    x0 = np.concatenate([model.referenceConfigurations["half_sitting"].copy(), np.zeros(model.nv)])
    gait = SimpleBipedGaitProblem(model, FEET["right"], FEET["left"])
    solvers = []
    for _ in range(problems):
        problem = gait.createWalkingProblem(x0, 0.6, 0.1, 0.03 / speed, 35, 10)
        solver = crocoddyl.SolverBoxFDDP(problem)
        solver.th_stop = 1e-7
        xs = [x0] * (problem.T + 1)
        us = problem.quasiStatic([x0] * problem.T)
        solver.solve(xs, us, 100, False, 0.1)
        problem.calc(list(solver.xs), list(solver.us))  # the datas (accelerations) of the final xs, us
        print(f"problem {len(solvers)}: cost {solver.cost:.6g}, {solver.iter} iterations", flush=True)
        solvers.append(solver)
        x0 = solver.xs[-1]
    return model, solvers


def knots(model, solvers) -> dict:
    """Every knot of every problem, impulse knots dropped (see module)."""
    data = model.createData()
    ids = {foot: model.getFrameId(frame) for foot, frame in FEET.items()}
    frame_foot = {frame: foot for foot, frame in FEET.items()}
    out = {
        "t": [],
        "xs": [],
        "us": [],
        "a": [],
        "contacts": [],
        "soles": {f: [] for f in FEET},
        "impulses": [],
    }
    t = 0.0
    for solver in solvers:
        runs = list(solver.problem.runningModels)
        for k, m in enumerate(runs):
            if getattr(m, "dt", 0.0) == 0:  # impulse: q unchanged, v jumps; the velocity before it kept
                out["impulses"].append(
                    {"knot": len(out["t"]), "v_before": np.asarray(solver.xs[k])[model.nq :].tolist()}
                )
                continue
            x = np.asarray(solver.xs[k])
            active = [n.replace("_contact", "") for n in m.differential.contacts.active_set]
            out["t"].append(t)
            out["xs"].append(x.tolist())
            out["us"].append(np.asarray(solver.us[k]).tolist())
            out["a"].append(np.asarray(solver.problem.runningDatas[k].differential.xout).tolist())
            out["contacts"].append(sorted(frame_foot[n] for n in active))
            _soles(model, data, x, ids, out)
            t += m.dt
    if solvers:  # the final knot
        x = np.asarray(solvers[-1].xs[-1])
        out["t"].append(t)
        out["xs"].append(x.tolist())
        _soles(model, data, x, ids, out)
    return out


def _soles(model, data, x, ids, out) -> None:
    pinocchio.framesForwardKinematics(model, data, x[: model.nq])
    for foot, fid in ids.items():
        placement = data.oMf[fid]
        out["soles"][foot].append(placement.translation.tolist() + placement.rotation.ravel().tolist())


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("out")
    p.add_argument("--problems", type=int, default=4)
    p.add_argument("--speed", type=float, default=1.0)
    args = p.parse_args()
    start = time.perf_counter()
    model, solvers = solve(args.problems, args.speed)
    out = knots(model, solvers)
    names = [model.names[j] for j in range(2, model.njoints)]  # after universe and the free flyer
    urdf = Path(args.out).with_name("talos_legs.urdf")
    legs_only_urdf(urdf)
    out.update(
        robot=robot_description(urdf.name),
        mass=float(pinocchio.computeTotalMass(model)),
        format="crocoddyl.biped_walk",
        source="crocoddyl.utils.biped.SimpleBipedGaitProblem, bipedal_walk_ubound settings",
        crocoddyl=crocoddyl.__version__ if hasattr(crocoddyl, "__version__") else "?",
        joints=names,
        q_index={n: int(model.joints[model.getJointId(n)].idx_q) for n in names},
        effort_limit={n: float(model.effortLimit[model.joints[model.getJointId(n)].idx_v]) for n in names},
        half_sitting=model.referenceConfigurations["half_sitting"].tolist(),
        speed=args.speed,
        solve_seconds=time.perf_counter() - start,
    )
    with open(args.out, "w") as f:
        json.dump(out, f)
    print(f"{len(out['t'])} knots, {out['t'][-1]:.3f} s, written to {args.out}")


if __name__ == "__main__":
    main()
