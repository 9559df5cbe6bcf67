"""The HOAP-3 step of the thesis planned with Drake's KinematicTrajectoryOptimization (B-splines, every
constraint at sampled normalised times), written as splines-only motion files for `safemotion verify`.

Run in the comparison environment (it needs only `drake` and NumPy):
    python benchmarks/compare/drake_step.py OUT_DIR [N ...]
For each N (default 7 13 31 61): OUT_DIR/drake_N.json and a line of JSON on stdout (solve time, T, status).

The plant: our HOAP-3 URDF with the non-leg joints made fixed, the right sole welded to the world (Drake
re-roots the tree: its gravity torques equal safemotion's to 1e-15 here), one actuator per leg joint.
The task is ours (swing sole from −5 cm to +5 cm, flat and at rest at both ends, every corner 1 cm up at
mid-step and 5 mm at 1/4 and 3/4, minimum time), with joint position and speed limits on the control points
(KTO's convex-hull bounds), torque limits and corners ≥ 0 at the N sampled times. KTO has no ZMP, friction
or contact-wrench constraint: those are what our verifier proves it misses.
"""

from __future__ import annotations

import json
import re
import sys
import time
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.inverse_kinematics import OrientationConstraint, PositionConstraint
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.planning import KinematicTrajectoryOptimization
from pydrake.solvers import Solve

ROOT = Path(__file__).resolve().parents[2]
URDF = ROOT / "src" / "safemotion" / "robot" / "data" / "hoap3.urdf"
LEGS = [
    f"{s}_{j}"
    for s in "rl"
    for j in ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
]
SOLE = {"x": (-0.040, 0.068), "y": (-0.0315, 0.0415)}  # left sole (m, sole frame): safemotion's HOAP-3 data
LEAN = [0, 0.2, -0.15, 0.3, -0.15, -0.2, 0, 0.2, -0.15, 0.3, -0.15, -0.2]  # safemotion's first guess
TAU_MAX = {
    "hip_yaw": 3.0,
    "hip_roll": 4.5,
    "hip_pitch": 3.0,
    "knee": 4.5,
    "ankle_pitch": 4.5,
    "ankle_roll": 3.0,
}


def plant_fixed_on_right_sole() -> MultibodyPlant:
    text = URDF.read_text()
    text = re.sub(
        r'<joint name="([^"]+)" type="revolute">',
        lambda m: m.group(0) if m.group(1) in LEGS else m.group(0).replace("revolute", "fixed"),
        text,
    )
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModelsFromString(text, "urdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("r_sole"), RigidTransform())
    for name in LEGS:
        plant.AddJointActuator(name, plant.GetJointByName(name), effort_limit=TAU_MAX[name.split("_", 1)[1]])
    plant.Finalize()
    return plant


def solve(plant, n: int) -> tuple[dict, object]:
    ctx = plant.CreateDefaultContext()
    index = [plant.GetJointByName(j).position_start() for j in LEGS]
    q0 = np.zeros(12)
    q0[index] = LEAN
    plant.SetPositions(ctx, q0)
    sole = plant.GetFrameByName("l_sole")
    y = float(plant.CalcRelativeTransform(ctx, plant.world_frame(), sole).translation()[1])
    kto = KinematicTrajectoryOptimization(plant.num_positions(), 10, 4, 0.5)
    kto.AddDurationCost(1.0)
    kto.AddDurationConstraint(0.05, 5.0)
    kto.AddPositionBounds(plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits())
    kto.AddVelocityBounds(-5.0 * np.ones(12), 5.0 * np.ones(12))
    for s in (0.0, 1.0):
        kto.AddPathVelocityConstraint(np.zeros(12), np.zeros(12), s)
        kto.AddPathAccelerationConstraint(np.zeros(12), np.zeros(12), s)
    world = plant.world_frame()
    for s, x in ((0.0, -0.05), (1.0, 0.05)):
        p = np.array([x, y, 0.0])
        kto.AddPathPositionConstraint(PositionConstraint(plant, world, p, p, sole, np.zeros(3), ctx), s)
        kto.AddPathPositionConstraint(
            OrientationConstraint(plant, world, RotationMatrix(), sole, RotationMatrix(), 0.0, ctx), s
        )
    corners = [np.array([cx, cy, 0.0]) for cx in SOLE["x"] for cy in SOLE["y"]]
    big = np.full(3, np.inf)
    for s, h in ((0.25, 0.005), (0.5, 0.01), (0.75, 0.005)):
        for c in corners:
            kto.AddPathPositionConstraint(
                PositionConstraint(plant, world, np.array([-np.inf, -np.inf, h]), big, sole, c, ctx), s
            )
    samples = np.linspace(0, 1, n)
    for s in samples[1:-1]:
        for c in corners:
            kto.AddPathPositionConstraint(
                PositionConstraint(plant, world, np.array([-np.inf, -np.inf, 0.0]), big, sole, c, ctx), s
            )
    kto.AddEffortBoundsAtNormalizedTimes(plant, samples, plant_context=ctx)
    prog = kto.get_mutable_prog()
    kto.SetInitialGuess(_guess(kto, q0))
    start = time.perf_counter()
    result = Solve(prog)
    seconds = time.perf_counter() - start
    traj = kto.ReconstructTrajectory(result)
    record = {
        "N": n,
        "solver": result.get_solver_id().name(),
        "success": bool(result.is_success()),
        "seconds": seconds,
        "duration_s": float(traj.end_time()),
    }
    return record, (traj, index)


def _guess(kto, q0):
    from pydrake.trajectories import BsplineTrajectory

    basis = kto.basis()
    return BsplineTrajectory(basis, [q0.reshape(-1, 1)] * basis.num_basis_functions())


def motion_file(traj, index) -> dict:
    """Splines-only motion file: per leg joint, the B-spline Drake found (time knots, degree 3)."""
    knots = np.asarray(traj.basis().knots(), float)
    points = np.hstack(traj.control_points())  # (12, n_control) in plant position order
    knots = knots - knots[0]
    return {
        "format": "safemotion.motion/1",
        "robot": "hoap3",
        "support": "right",
        "joints": LEGS,
        "duration": float(knots[-1]),
        "splines": [
            {"knots": knots.tolist(), "coefficients": points[i].tolist(), "degree": traj.basis().order() - 1}
            for i in index
        ],
        "task": {"name": "step (Drake KTO)", "continuous": ["q", "dq", "tau", "cone", "fz", "collision"]},
    }


if __name__ == "__main__":
    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    plant = plant_fixed_on_right_sole()
    for n in [int(a) for a in sys.argv[2:]] or [7, 13, 31, 61]:
        record, (traj, index) = solve(plant, n)
        path = out / f"drake_{n}.json"
        path.write_text(json.dumps(motion_file(traj, index)))
        print(json.dumps({**record, "file": str(path)}), flush=True)
