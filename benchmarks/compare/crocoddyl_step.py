"""The HOAP-3 step planned with Crocoddyl (BoxFDDP, contact dynamics on the right sole, the contact wrench
cone as a soft cost), exported as splines-only motion files for `safemotion verify`.

Run in its own environment (`pip install crocoddyl "pin==4.0.0"`: crocoddyl 3.2.1 with pin 4.1.0 corrupts
memory in its wrench-cone cost):
    python benchmarks/compare/crocoddyl_step.py OUT_DIR START.json [KNOTS ...]
START.json: {"duration_s": T, "posture": {leg joint: rad}} — the start posture (swing sole 5 cm behind, flat
on the floor) and duration of our certified energy step, so that both solve the same task: the swing sole
to 5 cm ahead, flat, 12 mm up at mid-step, on a fixed horizon T. KNOTS nodes (default 20 40), RK4.
Export: the exact cubic spline through the knot states' joint positions (scipy `make_interp_spline`, q̇ = 0
at both ends) — the motion the knots describe, not a fit to our family. The swing sole tracks the usual
Crocoddyl reference (flat, x from −5 to +5 cm, a 12 mm sine arc: our task's clearance at mid-step); the
cost is Crocoddyl's own; the energy reported is safemotion's electric energy of the exported motion.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import crocoddyl
import numpy as np
import pinocchio as pin
from scipy.interpolate import make_interp_spline

ROOT = Path(__file__).resolve().parents[2]
URDF = ROOT / "src" / "safemotion" / "robot" / "data" / "hoap3.urdf"
LEGS = [
    f"{s}_{j}"
    for s in "rl"
    for j in ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
]
MU, HALF = 0.5, (0.054, 0.0365)  # friction; the sole's half-length and half-width (m)
SOLE_CENTRE = np.array([0.014, -0.005, 0.0])  # right sole centre in its frame (m)


def reduced_model() -> pin.Model:
    full = pin.buildModelFromUrdf(str(URDF), pin.JointModelFreeFlyer())
    lock = [j for j in range(2, full.njoints) if full.names[j] not in LEGS]
    return pin.buildReducedModel(full, lock, pin.neutral(full))


def initial_state(model: pin.Model, posture: dict) -> np.ndarray:
    """Standing on the right sole at the world origin in `posture` (leg joint → rad), at rest."""
    data = model.createData()
    q = pin.neutral(model)
    for name, v in posture.items():
        q[model.joints[model.getJointId(name)].idx_q] = v
    pin.framesForwardKinematics(model, data, q)
    q[:7] = pin.SE3ToXYZQUAT(data.oMf[model.getFrameId("r_sole")].inverse())
    return np.concatenate([q, np.zeros(model.nv)])


def solve(model: pin.Model, duration: float, knots: int, posture: dict):
    state = crocoddyl.StateMultibody(model)
    actuation = crocoddyl.ActuationModelFloatingBase(state)
    rsole, lsole = model.getFrameId("r_sole"), model.getFrameId("l_sole")
    x0 = initial_state(model, posture)
    data = model.createData()
    pin.framesForwardKinematics(model, data, x0[: model.nq])
    left0 = data.oMf[lsole].copy()
    tau_max = np.array([model.effortLimit[model.joints[model.getJointId(n)].idx_v] for n in LEGS])
    order = np.argsort(
        [model.joints[model.getJointId(n)].idx_v for n in LEGS]
    )  # actuation order = idx_v order
    u_lim = tau_max[order]

    def node(weight_swing: float, target: pin.SE3 | None, height: float | None, terminal: bool = False):
        contacts = crocoddyl.ContactModelMultiple(state, actuation.nu)
        contacts.addContact(
            "right",
            crocoddyl.ContactModel6D(
                state, rsole, pin.SE3.Identity(), pin.LOCAL, actuation.nu, np.array([0.0, 30.0])
            ),
        )
        costs = crocoddyl.CostModelSum(state, actuation.nu)
        xreg = crocoddyl.ResidualModelState(state, x0, actuation.nu)
        costs.addCost("state", crocoddyl.CostModelResidual(state, xreg), 1e-2 if not terminal else 10.0)
        if not terminal:
            costs.addCost(
                "control",
                crocoddyl.CostModelResidual(state, crocoddyl.ResidualModelControl(state, actuation.nu)),
                1e-3,
            )
            cone = crocoddyl.WrenchCone(np.eye(3), MU / np.sqrt(2), np.array(HALF), 4, True)
            residual = crocoddyl.ResidualModelContactWrenchCone(state, rsole, cone, actuation.nu)
            bounds = crocoddyl.ActivationBounds(cone.lb, cone.ub)
            costs.addCost(
                "wrench_cone",
                crocoddyl.CostModelResidual(
                    state, crocoddyl.ActivationModelQuadraticBarrier(bounds), residual
                ),
                1e3,
            )
        if target is not None:
            costs.addCost(
                "swing",
                crocoddyl.CostModelResidual(
                    state, crocoddyl.ResidualModelFramePlacement(state, lsole, target, actuation.nu)
                ),
                weight_swing,
            )
        if height is not None:  # mid-step: the swing sole flat, `height` up, halfway
            lift = left0.copy()
            lift.translation = np.array([0.0, left0.translation[1], height])
            costs.addCost(
                "lift",
                crocoddyl.CostModelResidual(
                    state, crocoddyl.ResidualModelFramePlacement(state, lsole, lift, actuation.nu)
                ),
                1e4,
            )
        dmodel = crocoddyl.DifferentialActionModelContactFwdDynamics(
            state, actuation, contacts, costs, 0.0, True
        )
        dmodel.u_lb, dmodel.u_ub = -u_lim, u_lim
        return crocoddyl.IntegratedActionModelRK(dmodel, crocoddyl.RKType.four, duration / knots)

    def swing_reference(s: float) -> pin.SE3:  # the usual Crocoddyl foot reference: flat, a sine arc
        pose = left0.copy()
        pose.translation = np.array([-0.05 + 0.1 * s, left0.translation[1], 0.012 * np.sin(np.pi * s)])
        return pose

    end_pose = swing_reference(1.0)
    running = [node(1e4, swing_reference(k / knots), None) for k in range(knots)]
    terminal = node(1e5, end_pose, None, terminal=True)
    x_start = x0.copy()
    problem = crocoddyl.ShootingProblem(x_start, running, terminal)
    solver = crocoddyl.SolverBoxFDDP(problem)
    start = time.perf_counter()
    converged = solver.solve([x_start] * (knots + 1), problem.quasiStatic([x_start] * knots), 300)
    seconds = time.perf_counter() - start
    idx_q = [model.joints[model.getJointId(n)].idx_q for n in LEGS]
    q = np.array([x[: model.nq][idx_q] for x in solver.xs])
    return {
        "knots": knots,
        "converged": bool(converged),
        "iterations": int(solver.iter),
        "seconds": seconds,
        "cost": float(solver.cost),
        "duration_s": duration,
    }, q


def motion_file(q: np.ndarray, duration: float) -> dict:
    t = np.linspace(0, duration, q.shape[0])
    spline = make_interp_spline(t, q, k=3, bc_type=([(1, np.zeros(12))], [(1, np.zeros(12))]))
    return {
        "format": "safemotion.motion/1",
        "robot": "hoap3",
        "support": "right",
        "joints": LEGS,
        "duration": duration,
        "splines": [
            {"knots": spline.t.tolist(), "coefficients": spline.c[:, j].tolist(), "degree": 3}
            for j in range(12)
        ],
        "task": {"name": "step (Crocoddyl)", "continuous": ["q", "dq", "tau", "cone", "fz", "collision"]},
    }


if __name__ == "__main__":
    out, start = Path(sys.argv[1]), json.loads(Path(sys.argv[2]).read_text())
    out.mkdir(parents=True, exist_ok=True)
    model = reduced_model()
    duration = float(start["duration_s"])
    for knots in [int(a) for a in sys.argv[3:]] or [20, 40]:
        record, q = solve(model, duration, knots, start["posture"])
        path = out / f"crocoddyl_{knots}.json"
        path.write_text(json.dumps(motion_file(q, duration)))
        print(json.dumps({**record, "file": str(path)}), flush=True)
