"""The step of docs/SPEC.md §4.6 (thesis §4.6): on the support foot, the swing foot goes from `length` behind
to `length` ahead, flat and parallel to the support foot at both ends, lifted on the way."""

from __future__ import annotations

import casadi as ca
import numpy as np

from safemotion.certify.constraints import (
    DEFAULT_SAFETY,
    TASK_KINDS,
    Safety,
    contact_kinds,
    corner_height,
    sole_corners,
)
from safemotion.errors import InvalidInput
from safemotion.model.quantities import SymbolicModel, build_model
from safemotion.robot.load import Robot, check_foot
from safemotion.robot.proportions import proportions
from safemotion.tasks.task import Condition, Task, at_least, equal

STEP_LENGTH = 0.05  # m, each way on HOAP-3 (thesis: 5 cm behind → 5 cm in front); × the leg ratio
CLEARANCE = 0.01  # m on HOAP-3, every sole corner above the floor at mid-step (half at 1/4 and 3/4); × leg


def swing_pose(values: dict) -> ca.SX:
    """Swing sole position (m, support sole frame) and orientation error vee(R − Rᵀ)/2 (rad, ≈ angles)."""
    r = ca.reshape(values["swing_rotation"], 3, 3).T  # stored row-major
    return ca.vertcat(
        values["swing_position"], (r[2, 1] - r[1, 2]) / 2, (r[0, 2] - r[2, 0]) / 2, (r[1, 0] - r[0, 1]) / 2
    )


def swing_corner_heights(robot: Robot, swing: str):
    corners = list(sole_corners(robot, swing).values())
    return lambda values: ca.vertcat(*[corner_height(values, cx, cy) for cx, cy in corners])


def static_values(robot: Robot, support: str, posture, model: SymbolicModel | None = None) -> dict:
    """Every quantity (QUANTITIES' names) of `robot` standing still on `support` in `posture` (rad, leg_joints
    order; None: the zero posture); `model`: `build_model(robot, support)` if already at hand."""
    model = build_model(robot, support) if model is None else model
    n = len(robot.leg_joints)
    q = np.zeros(n) if posture is None else np.asarray(posture, float)
    return {
        k: np.asarray(v).ravel() for k, v in zip(model.names, model.pointwise(q, np.zeros(n), np.zeros(n)))
    }


def lateral_offset(robot: Robot, support: str) -> float:
    """Lateral position (m) of the swing sole in the support sole frame, the robot in its "stand" posture
    (the zero posture when it has none)."""
    return float(static_values(robot, support, robot.posture("stand"))["swing_position"][1])


def step_task(
    robot: Robot,
    support: str = "right",
    cost: str = "duration",
    length: float | None = None,
    clearance: float | None = None,
    n_coefficients: int = 5,
    width: float | None = None,
    contact: str = "cone",
    safety: Safety = DEFAULT_SAFETY,
    duration: float | None = None,
) -> Task:
    """A forward step of the swing foot from −length to +length (m, support sole frame x), at lateral
    offset `width` (m; default: the feet's offset at the zero posture), lifting every sole corner
    `clearance` (m) at mid-step (`length`, `clearance` None: STEP_LENGTH, CLEARANCE times the robot's leg
    ratio to HOAP-3); `contact` model "cone" (default) or "thesis"; limits shrunk by `safety`;
    `duration` (s) fixes T (default: T is optimised)."""
    support = check_foot(support)
    swing = "left" if support == "right" else "right"
    scale = proportions(robot).leg
    length = STEP_LENGTH * scale if length is None else length
    clearance = CLEARANCE * scale if clearance is None else clearance
    for name, value in (("length", length), ("clearance", clearance)):
        if not (np.isfinite(value) and value >= 0):
            raise InvalidInput(f"step {name} must be a finite number ≥ 0 (m), got {value!r}")
    if duration is not None and not (np.isfinite(duration) and duration > 0):
        raise InvalidInput(f"step duration must be a positive number of seconds, got {duration!r}")
    y = lateral_offset(robot, support) if width is None else float(width)
    heights = swing_corner_heights(robot, swing)
    conditions: list[Condition] = [
        equal("start_pose", 0.0, swing_pose, [-length, y, 0, 0, 0, 0]),
        equal("end_pose", 1.0, swing_pose, [length, y, 0, 0, 0, 0]),
        at_least("clearance_mid", 0.5, heights, [clearance] * 4),
        at_least("clearance_quarter", 0.25, heights, [clearance / 2] * 4),
        at_least("clearance_three_quarters", 0.75, heights, [clearance / 2] * 4),
    ]
    posture = robot.posture(f"lean_{support}")  # the first guess: the CoM over the support sole, if known
    parameters = {
        "length_m": length,
        "width_m": y,
        "clearance_m": clearance,
        "swing": swing,
        "duration_s": duration,
    }
    if cost == "energy":
        # The ground does no work: ∫ Σ Γ q̇ dt = m g Δz_CoM. Fixing the CoM height at both ends (to the
        # first guess's) makes that term vanish, so the optimiser cannot "earn" energy by crouching.
        height = float(static_values(robot, support, posture)["com"][2])
        com_z = lambda values: values["com"][2]  # noqa: E731
        conditions += [
            equal("com_height_start", 0.0, com_z, height),
            equal("com_height_end", 1.0, com_z, height),
        ]
        parameters["com_height_m"] = height
    return Task(
        name="step",
        support=support,
        conditions=tuple(conditions),
        cost=cost,
        continuous=contact_kinds(contact) + TASK_KINDS,
        safety=safety,
        n_coefficients=n_coefficients,
        initial_posture=posture,
        parameters=parameters,
        **({"duration_bounds": (duration, duration), "initial_duration": duration} if duration else {}),
    )
