"""A continuous gait (issue 28): steps that never stop, as one swing and one weight transfer per step.

One cycle on the right foot: the **swing** (single support, both spline ends free) takes the left sole from
`length` behind the right one to `length` ahead, still (zero twist and zero twist rate) at lift-off and at
touchdown, lifted on the way; the **transfer** (double support, both ends free) moves the weight onto the
left foot while the body keeps moving, from the state the swing leaves to the mirror image of the state it
started in. The next cycle is the mirror image of this one (`mirrored`), on the left foot, and hands the
state back: swing, transfer, mirrored swing, mirrored transfer, … join exactly (`trajectory.chain`), with one
knot spacing h for all. Average speed: 2·length per (T_swing + T_transfer).
"""

from __future__ import annotations

import math
from dataclasses import replace

import casadi as ca
import numpy as np

from safemotion.certify.constraints import DEFAULT_SAFETY, TASK_KINDS, TRANSFER_KINDS, Safety, contact_kinds
from safemotion.errors import InvalidInput
from safemotion.robot.load import Robot
from safemotion.robot.mirror import REFLECT, mirror
from safemotion.robot.proportions import proportions
from safemotion.tasks.step import CLEARANCE, STEP_LENGTH, lateral_offset, swing_corner_heights, swing_pose
from safemotion.tasks.task import Condition, Task, at_least, equal
from safemotion.tasks.walk import pelvis_pose
from safemotion.trajectory.bspline import JointTrajectory
from safemotion.trajectory.motion import Motion

FREE_ENDS = ("free", "free")
PELVIS_TILT_MAX = math.radians(
    5.0
)  # rad from upright, at τ = 0, 0.1, …, 1 (the robot's own bound if tighter)


def _still(name: str, tau: float) -> Condition:
    """The swing sole's twist and its rate zero at τ (its pose's derivatives in the support sole frame)."""

    def rates(values):
        pose, q, dq, ddq = swing_pose(values), values["q"], values["dq"], values["ddq"]
        jacobian = ca.jacobian(pose, q)
        velocity = ca.mtimes(jacobian, dq)
        return ca.vertcat(velocity, ca.mtimes(jacobian, ddq) + ca.mtimes(ca.jacobian(velocity, q), dq))

    return equal(f"{name}_still", tau, rates, [0.0] * 12)


def _upright(robot: Robot, support: str) -> tuple[Condition, ...]:
    """The pelvis within PELVIS_TILT_MAX (or the robot's tighter bound) of upright at τ = 0, 0.1, …, 1."""
    tilt = min(PELVIS_TILT_MAX, robot.pelvis_tilt_max or math.inf)
    f = pelvis_pose(robot, support)
    return tuple(
        at_least(f"pelvis_{k / 10:g}", k / 10, lambda values: f(values["q"])[0], [math.cos(tilt)])
        for k in range(11)
    )


def _bounded(name: str, tau: float, speed: float, acceleration: float, n: int) -> Condition:
    """Every |q̇| ≤ speed (rad/s) and |q̈| ≤ acceleration (rad/s²) at τ."""
    high = (speed,) * n + (acceleration,) * n
    return Condition(
        f"{name}_speed", tau, lambda v: ca.vertcat(v["dq"], v["ddq"]), tuple(-x for x in high), high
    )


def gait_swing_task(
    robot: Robot,
    duration: float,
    n_spans: int,
    support: str = "right",
    length: float | None = None,
    clearance: float | None = None,
    safety: Safety = DEFAULT_SAFETY,
    end_speed: tuple[float, float] = (0.5, 5.0),
) -> Task:
    """The swing of one gait cycle (module docstring), T = `duration` s on `n_spans` knot spans; `length`,
    `clearance` (m) None: the thesis step's, scaled by the robot's leg ratio to HOAP-3; `end_speed`: at
    lift-off and touchdown every |q̇| (rad/s) and |q̈| (rad/s²) within these (what the transfer can take)."""
    scale = proportions(robot).leg
    length = STEP_LENGTH * scale if length is None else length
    clearance = CLEARANCE * scale if clearance is None else clearance
    y = lateral_offset(robot, support)
    heights = swing_corner_heights(robot, "left" if support == "right" else "right")
    conditions = (
        equal("lift_off_pose", 0.0, swing_pose, [-length, y, 0, 0, 0, 0]),
        equal("touchdown_pose", 1.0, swing_pose, [length, y, 0, 0, 0, 0]),
        _still("lift_off", 0.0),
        _still("touchdown", 1.0),
        *(
            _bounded(name, tau, *end_speed, len(robot.leg_joints))
            for name, tau in (("lift_off", 0.0), ("touchdown", 1.0))
        ),
        at_least("clearance_mid", 0.5, heights, [clearance] * 4),
        at_least("clearance_quarter", 0.25, heights, [clearance / 2] * 4),
        at_least("clearance_three_quarters", 0.75, heights, [clearance / 2] * 4),
        *_upright(robot, support),
    )
    return Task(
        name="gait_swing",
        support=support,
        conditions=conditions,
        continuous=contact_kinds("cone") + TASK_KINDS,
        safety=safety,
        n_coefficients=_coefficients(n_spans),
        duration_bounds=(duration, duration),
        initial_duration=duration,
        initial_posture=robot.posture(f"lean_{support}"),
        ends=FREE_ENDS,
        parameters={"length_m": length, "width_m": y, "clearance_m": clearance, "gait": "swing"},
    )


def gait_transfer_task(
    robot: Robot,
    swing: Motion,
    duration: float,
    n_spans: int,
    safety: Safety = DEFAULT_SAFETY,
) -> Task:
    """The transfer after `swing` (a planned `gait_swing_task` motion): double support, the weight from its
    support foot onto the one it landed, from the three control points `swing` ends with to the mirror
    image of the three it starts with, T = `duration` s on `n_spans` spans (the swing's knot spacing)."""
    points = swing.trajectory.control_points
    flip = mirror(robot)
    length, y = swing.task["length_m"], swing.task["width_m"]
    start, end = points[:, -3:], flip(points[:, :3])
    path = np.linspace(swing.trajectory.q([swing.duration])[0], flip(swing.trajectory.q([0.0])[0]), 11)
    return Task(
        name="gait_transfer",
        support=swing.support,
        conditions=_upright(robot, swing.support),
        continuous=TRANSFER_KINDS,
        safety=safety,
        n_coefficients=_coefficients(n_spans),
        phase="double",
        duration_bounds=(duration, duration),
        initial_duration=duration,
        chain_target=(length, y, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        initial_path=tuple(map(tuple, path)),
        ends=FREE_ENDS,
        start_points=tuple(map(tuple, start)),
        end_points=tuple(map(tuple, end)),
        parameters={
            "length_m": length,
            "width_m": y,
            "gait": "transfer",
            "load_ramp": "B-spline (0,0,0,…,1,1,1)",
        },
    )


def gait_start_task(
    robot: Robot, swing: Motion, duration: float, n_spans: int, safety: Safety = DEFAULT_SAFETY
):
    """From standing still (the posture free, the weight on the swing foot of `swing`, both soles where
    `swing` lifts off) into the state `swing` starts in: double support moving the weight onto `swing`'s
    support foot, at rest at the start, free at the end (`swing`'s first three control points)."""
    return _end_task(robot, swing, duration, n_spans, safety, start=True)


def gait_stop_task(
    robot: Robot, swing: Motion, duration: float, n_spans: int, safety: Safety = DEFAULT_SAFETY
):
    """From the state `swing` starts in (the gait's lift-off) to standing still: double support moving the
    weight off `swing`'s support foot onto the other one, free at the start, at rest at the end."""
    return _end_task(robot, swing, duration, n_spans, safety, start=False)


def _end_task(
    robot: Robot, swing: Motion, duration: float, n_spans: int, safety: Safety, start: bool
) -> Task:
    points = swing.trajectory.control_points[:, :3]
    length, y = swing.task["length_m"], swing.task["width_m"]
    other = "left" if swing.support == "right" else "right"
    departing = other if start else swing.support
    # the arriving sole in the departing sole's frame: the swing foot lifts off `length` behind the support
    target = (length, -y, 0.0) if start else (-length, y, 0.0)
    q = swing.trajectory.q([0.0])[0]
    return Task(
        name="gait_start" if start else "gait_stop",
        support=departing,
        conditions=_upright(robot, departing),
        continuous=TRANSFER_KINDS,
        safety=safety,
        n_coefficients=n_spans + 1,  # one end at rest, one free
        phase="double",
        duration_bounds=(duration, duration),
        initial_duration=duration,
        chain_target=(*target, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        initial_path=tuple(map(tuple, np.repeat(q[None, :], 11, axis=0))),
        ends=("rest", "free") if start else ("free", "rest"),
        **(
            {"end_points": tuple(map(tuple, points))}
            if start
            else {"start_points": tuple(map(tuple, points))}
        ),
        parameters={"length_m": length, "width_m": y, "gait": "start" if start else "stop"},
    )


def _coefficients(n_spans: int) -> int:
    if not isinstance(n_spans, int) or n_spans < 2:
        raise InvalidInput(f"a gait motion needs an integer number of knot spans ≥ 2, got {n_spans!r}")
    return n_spans + 3  # both ends free


def mirrored(robot: Robot, motion: Motion) -> Motion:
    """The mirror image of `motion` (joints swapped left/right with the robot's signs, on the other foot, its
    chain target reflected): exact, the same doubles up to sign."""
    motion = motion.for_robot(robot)
    flip = mirror(robot)
    traj = JointTrajectory(flip(motion.trajectory.coefficients), motion.duration, motion.trajectory.ends)
    task = dict(motion.task)
    task["support"] = "left" if motion.support == "right" else "right"
    if "chain_target" in task:
        t = np.asarray(task["chain_target"], float)
        rotation = REFLECT @ t[3:].reshape(3, 3) @ REFLECT
        task["chain_target"] = [*(REFLECT @ t[:3]).tolist(), *rotation.ravel().tolist()]
    if "width_m" in task:
        task["width_m"] = -task["width_m"]
    return replace(
        motion,
        support=task["support"],
        trajectory=traj,
        task=task,
        certified=None,
        certificate=None,
        solver=None,
    )
