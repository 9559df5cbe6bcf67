"""The two motions of a step of the library (docs/SPEC.md §6.2): the single-support swing from posture A to
posture B and the double-support transfer of the weight onto the foot that just landed (see
`tasks.postures`)."""

from __future__ import annotations

import numpy as np

from safemotion.certify.constraints import DEFAULT_SAFETY, TASK_KINDS, TRANSFER_KINDS, Safety, contact_kinds
from safemotion.model.double_support import ramp_coefficients
from safemotion.robot.load import Robot
from safemotion.robot.proportions import proportions
from safemotion.robot.workspace import Workspace
from safemotion.tasks.postures import Step, configuration, placement_pose, transfer_path
from safemotion.tasks.step import CLEARANCE, swing_corner_heights
from safemotion.tasks.task import Task, at_least
from safemotion.trajectory.bspline import SplineBasis

# s: the shortest weight transfer. The minimum-time transfers (0.48–0.55 s) move the whole weight in ≈ 0.15 s
# with the ZMP at the soles' corners; certified for the model, but in MuJoCo (joint PD on the closed chain,
# clipped torques) the departing foot slid 1.6–3.4 mm, turned up to 0.7°, and the torque demand reached
# 1.36 × the limit. At ≥ 0.8 s the replay stays within 1 mm and 0.5° (see the library tests).
TRANSFER_MIN_DURATION_S = 0.8


def swing_task(
    robot: Robot,
    step: Step,
    cost: str = "duration",
    n_coefficients: int = 5,
    safety: Safety = DEFAULT_SAFETY,
    clearance: float | None = None,
    workspace: Workspace | None = None,
) -> Task:
    """Single support on `step.support`: from posture A loaded on that foot to posture B loaded on it, both
    postures exact (first and last coefficients fixed), every swing-sole corner `clearance` (m; None:
    CLEARANCE × the robot's leg ratio to HOAP-3) above the floor at mid-swing (half of it at ¼ and ¾),
    the full contact wrench cone, ground and self-collision. The postures are kept in `workspace`."""
    ws, scale = Workspace.of(robot, workspace), proportions(robot)
    clearance = CLEARANCE * scale.leg if clearance is None else clearance
    heights = swing_corner_heights(robot, step.swing)
    start = configuration(robot, step.start.name, "placed", ws)
    end = configuration(robot, step.end.name, "support", ws)
    conditions = (
        at_least("clearance_mid", 0.5, heights, [clearance] * 4),
        at_least("clearance_quarter", 0.25, heights, [clearance / 2] * 4),
        at_least("clearance_three_quarters", 0.75, heights, [clearance / 2] * 4),
    )
    return Task(
        name="swing",
        support=step.support,
        conditions=conditions,
        cost=cost,
        continuous=contact_kinds("cone") + TASK_KINDS,
        safety=safety,
        n_coefficients=n_coefficients,
        initial_duration=0.6 * scale.time,
        fixed_ends=(tuple(start), tuple(end)),
        parameters={
            "step": step.name,
            "from": step.start.name,
            "to": step.end.name,
            "swing": step.swing,
            "clearance_m": clearance,
        },
    )


def transfer_task(
    robot: Robot,
    step: Step,
    cost: str = "duration",
    n_coefficients: int = 5,
    safety: Safety = DEFAULT_SAFETY,
    workspace: Workspace | None = None,
) -> Task:
    """Double support in posture B: the weight moves from `step.support` (departing; the tree's root) onto
    the foot that just landed, from B loaded on the support to B loaded on the placed foot; the load ramp
    K(τ) on the arriving foot, both feet's wrench cones, torques, speeds, limits and the closed chain
    (the arriving sole within 0.5 mm and 0.005 rad of where it landed); T ≥ TRANSFER_MIN_DURATION_S (× the
    robot's time ratio to HOAP-3, √ of its leg ratio).
    The postures are kept in `workspace`."""
    posture, ws, scale = step.end, Workspace.of(robot, workspace), proportions(robot).time
    start = configuration(robot, posture.name, "support", ws)
    end = configuration(robot, posture.name, "placed", ws)
    # first guess: a closed-chain path (IK with the CoM part of the way across) at the ramp's pace
    basis_tau = np.linspace(0.0, 1.0, 11)
    fractions = SplineBasis(n_coefficients).matrix(basis_tau) @ ramp_coefficients(n_coefficients)
    path = transfer_path(robot, posture.name, fractions, ws)
    return Task(
        name="transfer",
        support=posture.support,
        conditions=(),
        cost=cost,
        continuous=TRANSFER_KINDS,
        safety=safety,
        n_coefficients=n_coefficients,
        phase="double",
        duration_bounds=(TRANSFER_MIN_DURATION_S * scale, 5.0 * scale),
        initial_duration=TRANSFER_MIN_DURATION_S * scale,
        chain_target=tuple(placement_pose(robot, posture.name, ws)),
        fixed_ends=(tuple(start), tuple(end)),
        initial_path=tuple(map(tuple, path)),
        parameters={
            "posture": posture.name,
            "arriving": posture.placed,
            "load_ramp": "B-spline, coefficients (0, 0, …, 1, 1)",
        },
    )
