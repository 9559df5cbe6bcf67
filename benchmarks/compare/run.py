"""Other planners' motions through our verifier: the HOAP-3 step by Drake's KinematicTrajectoryOptimization
(`drake_step.py`) and by Crocoddyl (`crocoddyl_step.py`), each run in its own environment, verified from
the splines they wrote and checked densely, side by side with our own certified steps — in one run.

    python -m venv .venv-compare && .venv-compare/bin/pip install drake                      # once, ≈ 430 MB
    python -m venv .venv-croc && .venv-croc/bin/pip install crocoddyl "pin==4.0.0" scipy     # once
    .venv/bin/python benchmarks/compare/run.py [--python .venv-compare/bin/python]
        [--croc .venv-croc/bin/python]

Writes benchmarks/results/compare.md. Verification is `safemotion.certify.certify_splines` on the exact
splines in each file (thesis rows and the contact wrench cone, no safety margins); the dense check samples
10⁵ instants: worst |Γ|/Γ_max and how far the ZMP leaves the sole (1 = on its edge); then each motion is
replayed in MuJoCo (`safemotion.simulate`, torques clipped at the limits, 1 s hold).
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from _results import write_result  # noqa: E402

import safemotion as sm  # noqa: E402
from safemotion.certify.certificate import certify_splines  # noqa: E402
from safemotion.certify.constraints import (  # noqa: E402
    CONE_KINDS,
    THESIS_KINDS,
    Safety,  # noqa: E402
)
from safemotion.plan.methods import exchange  # noqa: E402
from safemotion.plan.problem import Problem  # noqa: E402
from safemotion.simulate.replay import Replay  # noqa: E402
from safemotion.tasks.step import step_task  # noqa: E402
from safemotion.trajectory.spline import SplineMotion  # noqa: E402

LABEL = {
    "dq": "q̇",
    "tau": "Γ",
    "zmp": "ZMP",
    "friction": "friction",
    "cone": "cone",
    "fz": "F_z",
    "collision": "collision",
    "q": "q",
    "ground": "ground",
}


def dense(robot, motion: SplineMotion, evaluator) -> tuple[float, float]:
    t = np.linspace(0, motion.duration, 100_000)
    out = evaluator.pointwise(*(motion.evaluate(t, d) for d in range(3)))
    tau = float(np.max(np.abs(out["tau"]) / robot.limit_array("tau_max")))
    (x0, x1), (y0, y1) = robot.soles["right"]["x"], robot.soles["right"]["y"]
    zmp = out["zmp"]
    outside = np.maximum(
        np.abs(zmp[:, 0] - (x0 + x1) / 2) / ((x1 - x0) / 2),
        np.abs(zmp[:, 1] - (y0 + y1) / 2) / ((y1 - y0) / 2),
    )
    return tau, float(np.max(outside))


def verdicts(robot, motion: SplineMotion) -> tuple[str, str, float]:
    cells, seconds = [], 0.0
    for kinds in (THESIS_KINDS, CONE_KINDS):
        cert = certify_splines(robot, motion, kinds, verdict=True)
        seconds += cert.stats["seconds"]
        worst = ", ".join(f"{LABEL[k]} {v:.3g} %" for k, v in cert.worst_violation_by_kind().items())
        cells.append(f"{cert.status}" + (f" ({worst})" if worst else ""))
    return cells[0], cells[1], seconds


def row(robot, evaluator, label: str, motion: SplineMotion, solve: float, energy: bool) -> str:
    thesis, cone, seconds = verdicts(robot, motion)
    tau, zmp = dense(robot, motion, evaluator)
    cost = f"{electric_energy(robot, motion):.4f} J" if energy else f"{motion.duration:.4f} s"
    sim = REPLAY.setdefault("replay", Replay(robot)).run(motion)
    physics = (
        f"{'**fell**' if sim.fell else 'up'}, yaw {sim.support_yaw_max_deg:.2f}°, slip "
        f"{sim.support_slip_max_mm:.2f} mm, demand {sim.torque_ratio_max:.2f}×"
    )
    return (
        f"| {label} | {solve:.1f} | {cost} | {seconds:.2f} | {thesis} | {cone} | {tau:.3f} | {zmp:.2f} | "
        f"{physics} |"
    )


REPLAY: dict = {}


def electric_energy(robot, motion: SplineMotion) -> float:
    """∫ Σ (k Γ² + Γ q̇) dt (J) of any spline motion: Gauss–Legendre, 8 nodes on each piece."""
    ev = sm.Evaluator.build(robot, "right")
    nodes, weights = np.polynomial.legendre.leggauss(8)
    bp = np.array([float(b) for b in motion.breakpoints])
    t = np.concatenate([(a + b) / 2 + (b - a) / 2 * nodes for a, b in zip(bp[:-1], bp[1:])])
    w = np.concatenate([(b - a) / 2 * weights for a, b in zip(bp[:-1], bp[1:])])
    return float(w @ ev.pointwise(*(motion.evaluate(t, d) for d in range(3)))["power"][:, 0])


def ours(robot, task) -> tuple[SplineMotion, float, float]:
    start = time.perf_counter()
    result = exchange(Problem.build(robot, task))
    d = result.motion.to_dict()
    return (
        SplineMotion.from_dict({k: d[k] for k in ("robot", "support", "joints", "splines")}),
        time.perf_counter() - start,
        result,
    )


def main(argv: list[str]) -> str:
    root = HERE.parents[1]
    python = (
        argv[argv.index("--python") + 1] if "--python" in argv else str(root / ".venv-compare/bin/python")
    )
    croc = argv[argv.index("--croc") + 1] if "--croc" in argv else str(root / ".venv-croc/bin/python")
    grids = [a for a in argv if a.isdigit()] or ["7", "13", "31", "61"]
    out = HERE.parents[1] / ".compare"
    robot = sm.load_robot("hoap3")
    evaluator = sm.Evaluator.build(robot, "right")
    lines = [
        "| planner (minimum time) | solve (s) | T | verify (s) | thesis rows (ZMP, friction) | contact "
        "wrench cone | max \\|Γ\\|/Γ_max (10⁵ samples) | ZMP / sole half-size (10⁵ samples) | MuJoCo, "
        "torques clipped |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    proc = subprocess.run(
        [python, str(HERE / "drake_step.py"), str(out), *grids], capture_output=True, text=True
    )
    if proc.returncode != 0:
        raise SystemExit(f"drake_step.py failed (is drake installed in {python}?):\n{proc.stderr[-2000:]}")
    for line in proc.stdout.splitlines():
        record = json.loads(line)
        motion = SplineMotion.from_dict(json.loads(Path(record["file"]).read_text()))
        label = f"Drake KTO ({record['solver']}), limits at N = {record['N']}"
        lines.append(row(robot, evaluator, label, motion, record["seconds"], energy=False))
        print(lines[-1], flush=True)
    for label, task in (
        (
            "safemotion exchange, thesis rows, no headroom",
            step_task(robot, contact="thesis", safety=Safety()),
        ),
        ("safemotion exchange, cone, 10 % headroom (default)", step_task(robot)),
    ):
        motion, solve, _ = ours(robot, task)
        lines.append(row(robot, evaluator, label, motion, solve, energy=False))
        print(lines[-1], flush=True)
    # Minimum energy on a fixed horizon: our certified energy step, then Crocoddyl on its T and start posture.
    lines += [
        "",
        "| planner (minimum energy, same T and start posture) | solve (s) | electric energy | verify (s) | "
        "thesis rows (ZMP, friction) | contact wrench cone | max \\|Γ\\|/Γ_max | ZMP / sole half-size | "
        "MuJoCo, torques clipped |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    motion, solve, result = ours(robot, step_task(robot, cost="energy"))
    lines.append(
        row(robot, evaluator, "safemotion exchange, cone, 10 % headroom (default)", motion, solve, True)
    )
    print(lines[-1], flush=True)
    start_file = out / "crocoddyl_start.json"
    out.mkdir(exist_ok=True)
    q0 = result.motion.trajectory.q([0.0])[0]
    start_file.write_text(
        json.dumps(
            {"duration_s": result.motion.duration, "posture": dict(zip(robot.leg_joints, q0.tolist()))}
        )
    )
    proc = subprocess.run(
        [croc, str(HERE / "crocoddyl_step.py"), str(out), str(start_file), "20", "40"],
        capture_output=True,
        text=True,
    )
    if proc.returncode != 0:
        lines.append(f"| Crocoddyl: not run ({croc}: {proc.stderr.strip().splitlines()[-1:] or 'failed'}) |")
    for line in proc.stdout.splitlines() if proc.returncode == 0 else []:
        record = json.loads(line)
        motion = SplineMotion.from_dict(json.loads(Path(record["file"]).read_text()))
        label = (
            f"Crocoddyl BoxFDDP, {record['knots']} RK4 knots (cubic through them), "
            f"{'converged' if record['converged'] else 'not converged'}"
        )
        lines.append(row(robot, evaluator, label, motion, record["seconds"], True))
        print(lines[-1], flush=True)
    return write_result("compare", "\n".join(lines))


if __name__ == "__main__":
    print(main(sys.argv[1:]))
