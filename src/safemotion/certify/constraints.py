"""The continuous constraints of SPEC §3 as one SX vector g ≤ 0, with names, limits and scales.

Two-sided bounds are split in two. ZMP-in-sole is written as four inequalities linear in
(F_z, M_x, M_y) (SPEC §3), e.g. p_x ≤ x_max ⟺ −M_y − x_max F_z ≤ 0 (valid while F_z > 0, which is
itself a constraint). `scale` is the constraint's range, used to report margins in % and to set the
bisection tolerance: 2·limit for q (range), q̇ and Γ; m·g·(sole length or width) for the ZMP forms;
(μ m g)² for friction; m·g for F_z; 0.1 m for the collision distance; 0.01 m for ground clearance.

"ground" (a task constraint, not in KINDS): the four corners of the swing sole stay above the floor,
z ≥ −CONTACT_TOLERANCE. The tolerance exists because a swing foot that starts and ends flat on the
floor has z = 0 exactly at t = 0 and t = T, where no bound can prove z ≥ 0 strictly; 0.5 mm is far
below the compliance of a rubber sole.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from safemotion.model.quantities import SymbolicModel

KINDS = ("q", "dq", "tau", "zmp", "friction", "fz", "collision")  # SPEC §3, every motion
TASK_KINDS = ("ground",)  # added by tasks that lift a foot off the floor
ALL_KINDS = KINDS + TASK_KINDS
CONTACT_TOLERANCE = 5e-4  # m


@dataclass(frozen=True)
class ConstraintInfo:
    name: str  # e.g. "tau_max[r_knee]", "zmp_x_max"
    kind: str  # one of KINDS
    scale: float  # range of the constraint, in g's units


def sole_corners(robot, foot: str) -> dict[str, tuple[float, float]]:
    """The four corners (m, sole frame) of `foot`'s sole rectangle, by name."""
    (x0, x1), (y0, y1) = robot.soles[foot]["x"], robot.soles[foot]["y"]
    return {"toe_left": (x1, y1), "toe_right": (x1, y0), "heel_left": (x0, y1), "heel_right": (x0, y0)}


def corner_height(values: dict, cx: float, cy: float):
    """Height (m) above the floor of the point (cx, cy, 0) of the swing sole frame."""
    r = values["swing_rotation"]  # row-major support←swing rotation
    return values["swing_position"][2] + r[6] * cx + r[7] * cy


def constraint_expressions(model: SymbolicModel, values: dict[str, ca.SX], kinds=KINDS):
    """(g, infos): g stacked so that every entry must be ≤ 0, built from model quantities `values`."""
    robot = model.robot
    weight = robot.mass * float(abs(model.tree.gravity[2]))
    rows, infos = [], []

    def add(expr, name, kind, scale):
        rows.append(expr)
        infos.append(ConstraintInfo(name, kind, float(scale)))

    for i, joint in enumerate(robot.leg_joints):
        lim = robot.limits[joint]
        if "q" in kinds:
            span = lim["q_max"] - lim["q_min"]
            add(values["q"][i] - lim["q_max"], f"q_max[{joint}]", "q", span)
            add(lim["q_min"] - values["q"][i], f"q_min[{joint}]", "q", span)
        if "dq" in kinds:
            add(values["dq"][i] - lim["dq_max"], f"dq_max[{joint}]", "dq", 2 * lim["dq_max"])
            add(-lim["dq_max"] - values["dq"][i], f"dq_min[{joint}]", "dq", 2 * lim["dq_max"])
        if "tau" in kinds:
            add(values["tau"][i] - lim["tau_max"], f"tau_max[{joint}]", "tau", 2 * lim["tau_max"])
            add(-lim["tau_max"] - values["tau"][i], f"tau_min[{joint}]", "tau", 2 * lim["tau_max"])
    w = values["wrench"]
    fz, mx, my = w[2], w[3], w[4]
    (x0, x1), (y0, y1) = robot.soles[model.support]["x"], robot.soles[model.support]["y"]
    if "zmp" in kinds:
        add(-my - x1 * fz, "zmp_x_max", "zmp", weight * (x1 - x0))
        add(my + x0 * fz, "zmp_x_min", "zmp", weight * (x1 - x0))
        add(mx - y1 * fz, "zmp_y_max", "zmp", weight * (y1 - y0))
        add(y0 * fz - mx, "zmp_y_min", "zmp", weight * (y1 - y0))
    if "friction" in kinds:
        add(values["friction"], "friction", "friction", (robot.mu * weight) ** 2)
    if "fz" in kinds:
        add(-fz, "fz_min", "fz", weight)
    if "collision" in kinds:
        add(-values["collision_distance"], "self_collision", "collision", 0.1)
    if "ground" in kinds:
        for name, (cx, cy) in sole_corners(robot, model.swing).items():
            add(-corner_height(values, cx, cy) - CONTACT_TOLERANCE, f"ground[{name}]", "ground", 0.01)
    return ca.vertcat(*rows), infos
