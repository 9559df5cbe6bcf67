"""The two motions of a step of the library (docs/SPEC.md §6.2): the single-support swing from posture A to
posture B and the double-support transfer of the weight onto the foot that just landed (see
`tasks.postures`)."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from safemotion.certify.constraints import DEFAULT_SAFETY, TASK_KINDS, TRANSFER_KINDS, Safety, contact_kinds
from safemotion.model.double_support import ramp_coefficients
from safemotion.model.quantities import build_model
from safemotion.model.rnea import rnea
from safemotion.robot.load import Robot
from safemotion.robot.proportions import proportions
from safemotion.robot.tree import support_tree
from safemotion.robot.workspace import Workspace
from safemotion.tasks.postures import Step, configuration, placement_pose, transfer_path
from safemotion.tasks.step import CLEARANCE, static_values, swing_corner_heights
from safemotion.tasks.task import Condition, Task, at_least
from safemotion.trajectory.bspline import SplineBasis

PELVIS_INSTANTS = tuple(k / 10 for k in range(1, 10))  # τ of `pelvis_steady` (the ends: solved stances)
APPROACH_INSTANTS = (0.9, 0.95)  # τ of `touchdown_approach`


def pelvis_pose(robot: Robot, support: str) -> ca.Function:
    """q (rad, leg_joints order) → (the vertical component of the pelvis's z axis: the cosine of its tilt
    from upright, the height (m) of its origin above the floor), the tree rooted at the `support` sole lying
    flat. The pelvis is the free base: its origin is what the replay's fall drop measures."""
    tree = support_tree(robot, support)
    q, zero = ca.SX.sym("q", len(robot.leg_joints)), ca.SX.zeros(len(robot.leg_joints))
    pelvis = [b.name for b in tree.bodies].index(robot.pin_model.names[1])  # the free base (URDF root link)
    frame = rnea(tree, q, zero, zero).world[pelvis]
    return ca.Function("pelvis_pose", [q], [ca.vertcat(frame.R[2, 2], frame.p[2])])


def pelvis_steady(
    robot: Robot, support: str, ends: tuple, workspace: Workspace | None = None
) -> tuple[Condition, ...]:
    """At τ = 0.1, 0.2, …, 0.9 of a library motion on `support` from posture ends[0] to ends[1] (rad): the
    pelvis within `robot.pelvis_tilt_max` (rad) of upright and at most `robot.pelvis_drop_max` (m) below the
    lower of its heights at the ends; none for a robot that bounds neither (each bound None: unbounded).
    Kept in `workspace`."""
    tilt, drop = robot.pelvis_tilt_max, robot.pelvis_drop_max
    if tilt is None and drop is None:
        return ()
    f = Workspace.of(robot, workspace).cached(
        ("walk.pelvis_pose", support), lambda: pelvis_pose(robot, support)
    )
    lowest = min(float(f(q)[1]) for q in ends)
    lower = (
        -math.inf if tilt is None else math.cos(tilt),
        -math.inf if drop is None else lowest - drop,
    )
    return tuple(
        at_least(f"pelvis_{tau:g}", tau, lambda values: f(values["q"]), lower) for tau in PELVIS_INSTANTS
    )


def touchdown_approach(
    robot: Robot, step: Step, end: np.ndarray, workspace: Workspace | None = None
) -> tuple[Condition, ...]:
    """At τ = 0.9 and 0.95 of the swing of `step` ending in posture `end` (rad): every swing-sole corner at
    least `robot.touchdown_slope` × the sole origin's horizontal distance (m) to where it lands above the
    floor, so the foot comes down steeply instead of skimming the floor into place (none for a robot
    without a slope). The distance is smoothed by 0.1 mm at zero: √(d² + 10⁻⁸) − 10⁻⁴. The symbolic model
    that places the landing is kept in `workspace` (0.09 s a swing task to build)."""
    slope = robot.touchdown_slope
    if slope is None:
        return ()
    model = Workspace.of(robot, workspace).cached(
        ("walk.model", step.support), lambda: build_model(robot, step.support)
    )
    land = ca.DM(static_values(robot, step.support, end, model)["swing_position"][:2])
    heights = swing_corner_heights(robot, step.swing)

    def clearance(values):
        distance = ca.sqrt(ca.sumsqr(values["swing_position"][:2] - land) + 1e-8) - 1e-4
        return heights(values) - slope * distance

    return tuple(at_least(f"approach_{tau:g}", tau, clearance, [0.0] * 4) for tau in APPROACH_INSTANTS)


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
    the full contact wrench cone, ground and self-collision, the pelvis steady if the robot bounds its tilt
    or drop (`pelvis_steady`). The postures are kept in `workspace`."""
    ws, scale = Workspace.of(robot, workspace), proportions(robot)
    clearance = CLEARANCE * scale.leg if clearance is None else clearance
    heights = swing_corner_heights(robot, step.swing)
    start = configuration(robot, step.start.name, "placed", ws)
    end = configuration(robot, step.end.name, "support", ws)
    conditions = (
        (
            at_least("clearance_mid", 0.5, heights, [clearance] * 4),
            at_least("clearance_quarter", 0.25, heights, [clearance / 2] * 4),
            at_least("clearance_three_quarters", 0.75, heights, [clearance / 2] * 4),
        )
        + pelvis_steady(robot, step.support, (start, end), ws)
        + touchdown_approach(robot, step, end, ws)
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
            **_pelvis_parameters(robot),
            **({} if robot.touchdown_slope is None else {"touchdown_slope": robot.touchdown_slope}),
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
    (the arriving sole within 0.5 mm and 0.005 rad of where it landed), the pelvis steady if the robot bounds
    its tilt or drop (`pelvis_steady`); T ≥ TRANSFER_MIN_DURATION_S (× the robot's time ratio to HOAP-3, √ of
    its leg ratio).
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
        cost=cost,
        continuous=TRANSFER_KINDS,
        safety=safety,
        n_coefficients=n_coefficients,
        conditions=pelvis_steady(robot, posture.support, (start, end), ws),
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
            **_pelvis_parameters(robot),
        },
    )


def _pelvis_parameters(robot: Robot) -> dict:
    """The task parameters recording the robot's pelvis bounds (none when unbounded: the task as before)."""
    out = {}
    if robot.pelvis_tilt_max is not None:
        out["pelvis_tilt_max_rad"] = robot.pelvis_tilt_max
    if robot.pelvis_drop_max is not None:
        out["pelvis_drop_max_m"] = robot.pelvis_drop_max
    return out
