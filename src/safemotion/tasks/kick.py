"""The kick of docs/SPEC.md §5.2 (thesis §5.2): on the support foot, the swing foot starts and ends beside
it in the same posture and, at T/2, its contact point meets the ball at height h and distance x ahead
of the support foot's tip, moving forward at the impact speed.

Contact point: the middle of the swing sole's toe edge (swing sole frame, z = 0). Target: the point of
the ball's surface at height h facing the robot, for a ball of diameter `ball_diameter` resting on the
floor with its rearmost point x ahead of the support sole's toe: (x_toe + x + r − √(r² − (h − r)²),
y, h) in the support sole frame, y the swing foot's lateral position.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from safemotion.certify.constraints import DEFAULT_SAFETY, TASK_KINDS, Safety, contact_kinds
from safemotion.errors import InvalidInput
from safemotion.robot.load import Robot, check_foot
from safemotion.tasks.step import lateral_offset, swing_pose
from safemotion.tasks.task import Task, equal

BALL_DIAMETER = 0.06  # m
IMPACT_SPEED = 0.5  # m/s, forward (support sole frame x)
KICK_X_RANGE_M = (
    -1.0,
    1.0,
)  # ball position accepted ahead of the support toe, m (the atlas covers −1 … 5 cm;
# beyond the leg's reach the full re-plan proves the kick infeasible in seconds)
KICK_DEFAULT_X_M, KICK_DEFAULT_H_M = 0.01, 0.03  # the thesis's kick: ball 1 cm ahead, hit 3 cm up
KICK_H_RANGE_M = (0.0, BALL_DIAMETER)  # impact height on the ball, exclusive (kick_target checks it)


def point_state(point: np.ndarray):
    """values → position (m) and velocity (m/s) of a point fixed in the swing sole frame (support frame)."""
    c = ca.DM(point)

    def quantity(values):
        r = ca.reshape(values["swing_rotation"], 3, 3).T
        offset = ca.mtimes(r, c)
        return ca.vertcat(
            values["swing_position"] + offset,
            values["swing_velocity"] + ca.cross(values["swing_angular_velocity"], offset),
        )

    return quantity


def kick_target(
    robot: Robot,
    x: float,
    h: float,
    support: str = "right",
    ball_diameter: float = BALL_DIAMETER,
    lateral: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(contact point in the swing sole frame, target in the support sole frame), m. `lateral`: the
    swing foot's lateral offset (default: computed from the robot's zero posture)."""
    support = check_foot(support)
    swing = "left" if support == "right" else "right"
    r = ball_diameter / 2
    for name, value in (("x", x), ("h", h), ("ball_diameter", ball_diameter)):
        if not math.isfinite(value):
            raise InvalidInput(f"kick {name} must be finite, got {value!r}")
    if not (0 < h < ball_diameter):
        raise InvalidInput(f"impact height h must be in (0, {ball_diameter}) m (on the ball), got {h!r}")
    y = lateral_offset(robot, support) if lateral is None else lateral
    sx1, (sy0, sy1) = robot.soles[swing]["x"][1], robot.soles[swing]["y"]
    contact = np.array([sx1, (sy0 + sy1) / 2, 0.0])
    toe = robot.soles[support]["x"][1]
    target = np.array([toe + x + r - math.sqrt(r * r - (h - r) ** 2), y + (sy0 + sy1) / 2, h])
    return contact, target


def kick_task(
    robot: Robot,
    x: float = KICK_DEFAULT_X_M,
    h: float = KICK_DEFAULT_H_M,
    support: str = "right",
    cost: str = "energy",
    speed: float = IMPACT_SPEED,
    ball_diameter: float = BALL_DIAMETER,
    n_coefficients: int = 5,
    duration: float | None = None,
    contact: str = "cone",
    safety: Safety = DEFAULT_SAFETY,
) -> Task:
    """Kick a ball x (m) ahead of the support toe, at height h (m), at T/2, foot moving forward at
    `speed` (m/s). `duration` (s) fixes T (default: T is optimised). `contact` model "cone" (default) or
    "thesis"; limits shrunk by `safety`."""
    support = check_foot(support)
    swing = "left" if support == "right" else "right"
    kinds = contact_kinds(contact) + TASK_KINDS
    if not math.isfinite(speed):
        raise InvalidInput(f"kick speed must be finite, got {speed!r}")
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise InvalidInput(f"kick duration must be a positive number of seconds, got {duration!r}")
    y = lateral_offset(robot, support)
    contact, target = kick_target(robot, x, h, support, ball_diameter, lateral=y)
    conditions = (
        equal("start_pose", 0.0, swing_pose, [0.0, y, 0, 0, 0, 0]),
        equal("impact", 0.5, point_state(contact), np.concatenate([target, [speed, 0.0, 0.0]])),
    )
    impact = {
        "tau": 0.5,
        "contact_point_swing_sole_m": contact.tolist(),
        "target_support_sole_m": target.tolist(),
        "velocity_m_s": [speed, 0.0, 0.0],
    }
    return Task(
        name="kick",
        support=support,
        conditions=conditions,
        cost=cost,
        continuous=kinds,
        safety=safety,
        n_coefficients=n_coefficients,
        initial_posture=robot.posture(f"lean_{support}"),
        initial_duration=duration or 1.0,
        periodic=True,
        impact=impact,
        **({"duration_bounds": (duration, duration)} if duration else {}),
        parameters={
            "x_m": x,
            "h_m": h,
            "ball_diameter_m": ball_diameter,
            "swing": swing,
            "width_m": y,
            "duration_s": duration,
        },
    )
