"""The kick of docs/SPEC.md §5.2 (thesis §5.2): on the support foot, the swing foot starts and ends beside
it in the same posture and, at T/2, its contact point meets the ball at height h and distance x ahead
of the support foot's tip, moving forward at the impact speed.

The numbers are the thesis's for HOAP-3 (a 6 cm ball 1 cm ahead, hit 3 cm up at 0.5 m/s); another robot's
kick is that one scaled by its proportions (`kick_scale`, `robot.proportions`): the ball, its position and
every range by the leg ratio (the same kick drawn larger), the impact speed by its square root (the same
Froude number v²/(g·leg): the swing is a pendulum of the leg's length, its speeds grow as √leg, as the
step's durations do). HOAP-3's ratios are exactly 1.0, so its kick is bit for bit the thesis's.

Contact point: the middle of the swing sole's toe edge (swing sole frame, z = 0). Target: the point of
the ball's surface at height h facing the robot, for a ball of diameter `ball_diameter` resting on the
floor with its rearmost point x ahead of the support sole's toe: (x_toe + x + r − √(r² − (h − r)²),
y, h) in the support sole frame, y the swing foot's lateral position.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from safemotion.certify.constraints import DEFAULT_SAFETY, TASK_KINDS, Safety, contact_kinds
from safemotion.errors import InvalidInput
from safemotion.robot.load import Robot, check_foot
from safemotion.robot.proportions import proportions
from safemotion.tasks.step import lateral_offset, swing_pose
from safemotion.tasks.task import Task, equal

# HOAP-3's (the thesis's); another robot's: `kick_scale`
BALL_DIAMETER = 0.06  # m; × the leg ratio
IMPACT_SPEED = 0.5  # m/s, forward (support sole frame x); × √(leg ratio)
KICK_X_RANGE_M = (
    -1.0,
    1.0,
)  # ball position accepted ahead of the support toe, m (the atlas covers −1 … 5 cm;
# beyond the leg's reach the full re-plan proves the kick infeasible in seconds); × the leg ratio
KICK_DEFAULT_X_M, KICK_DEFAULT_H_M = 0.01, 0.03  # the thesis's kick: ball 1 cm ahead, hit 3 cm up; × leg
KICK_H_RANGE_M = (0.0, BALL_DIAMETER)  # impact height on the ball, exclusive (kick_target checks it)


@dataclass(frozen=True)
class KickScale:
    """A robot's kick (module docstring): HOAP-3's numbers times its leg ratio `leg` (lengths, m) or √leg
    (the impact speed, m/s)."""

    robot: str
    leg: float  # the leg ratio to HOAP-3 (`Proportions.leg`)
    ball_diameter: float  # m
    x: float  # m, the default ball position ahead of the support toe
    h: float  # m, the default impact height
    speed: float  # m/s
    x_range: tuple[float, float]  # m, ball positions accepted
    h_range: tuple[float, float]  # m, impact heights accepted: (0, ball diameter), both ends excluded

    def check(self, x: float, h: float, names: tuple[str, str] = ("kick x", "kick h")) -> None:
        """`InvalidInput` unless the ball at x (m) ahead of the support toe, hit at h (m), is in this
        robot's ranges; the message names the value (`names`), the robot and its ranges in cm."""
        (x0, x1), (h0, h1) = self.x_range, self.h_range
        for name, value in zip(names, (x, h)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise InvalidInput(f"{name} must be a finite number, got {value!r}")
        if not x0 <= x <= x1:
            raise InvalidInput(
                f"{names[0]} {x * 100:g} cm is outside {self.robot}'s range of ball positions "
                f"[{x0 * 100:.4g}, {x1 * 100:.4g}] cm{self._scaled(f'±{KICK_X_RANGE_M[1] * 100:g} cm')}"
            )
        if not h0 < h < h1:
            raise InvalidInput(
                f"{names[1]} {h * 100:g} cm is outside {self.robot}'s range of impact heights ({h0 * 100:g}, "
                f"{h1 * 100:.4g}) cm: on its ball of {self.ball_diameter * 100:.4g} cm"
                + self._scaled(f"{BALL_DIAMETER * 100:g} cm")
            )

    def _scaled(self, hoap3: str) -> str:
        """' (HOAP-3's … × its leg ratio …)' on another robot than HOAP-3 (ratio 1), else ''."""
        return "" if self.leg == 1.0 else f" (HOAP-3's {hoap3} × its leg ratio {self.leg:g})"


def kick_scale(robot: Robot) -> KickScale:
    """`robot`'s kick: HOAP-3's scaled by its proportions (module docstring); HOAP-3's exactly."""
    p = proportions(robot)
    leg, speed = p.leg, p.time  # time: √leg, rounded as the ratios are (exactly 1.0 on HOAP-3)
    ball = BALL_DIAMETER * leg
    return KickScale(
        robot.name,
        leg,
        ball,
        KICK_DEFAULT_X_M * leg,
        KICK_DEFAULT_H_M * leg,
        IMPACT_SPEED * speed,
        (KICK_X_RANGE_M[0] * leg, KICK_X_RANGE_M[1] * leg),
        (KICK_H_RANGE_M[0] * leg, ball),
    )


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
    ball_diameter: float | None = None,
    lateral: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(contact point in the swing sole frame, target in the support sole frame), m. `ball_diameter` None:
    the robot's (`kick_scale`). `lateral`: the swing foot's lateral offset (default: computed from the
    robot's "stand" posture)."""
    support = check_foot(support)
    swing = "left" if support == "right" else "right"
    if ball_diameter is None:
        ball_diameter = kick_scale(robot).ball_diameter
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
    x: float | None = None,
    h: float | None = None,
    support: str = "right",
    cost: str = "energy",
    speed: float | None = None,
    ball_diameter: float | None = None,
    n_coefficients: int = 5,
    duration: float | None = None,
    contact: str = "cone",
    safety: Safety = DEFAULT_SAFETY,
    lateral: float | None = None,
) -> Task:
    """Kick a ball of `ball_diameter` (m) x (m) ahead of the support toe, at height h (m), at T/2, foot
    moving forward at `speed` (m/s); each None: the robot's (`kick_scale`: HOAP-3's 1 cm, 3 cm, 0.5 m/s,
    6 cm scaled). `duration` (s) fixes T (default: T is optimised). `contact` model "cone" (default) or
    "thesis"; limits shrunk by `safety`. `lateral` (m): the support sole's `lateral_offset`, when the caller
    has it (it builds the robot's symbolic model: ≈ 40 ms)."""
    scale = kick_scale(robot)
    x = scale.x if x is None else x
    h = scale.h if h is None else h
    speed = scale.speed if speed is None else speed
    ball_diameter = scale.ball_diameter if ball_diameter is None else ball_diameter
    support = check_foot(support)
    swing = "left" if support == "right" else "right"
    kinds = contact_kinds(contact) + TASK_KINDS
    if not math.isfinite(speed):
        raise InvalidInput(f"kick speed must be finite, got {speed!r}")
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise InvalidInput(f"kick duration must be a positive number of seconds, got {duration!r}")
    y = lateral_offset(robot, support) if lateral is None else lateral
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
