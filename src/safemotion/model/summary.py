"""A robot model in a few lines: mass, CoM at rest, friction, each leg joint's limits, the soles."""

from __future__ import annotations

import math

import numpy as np

from safemotion.model.evaluate import Evaluator
from safemotion.robot.load import Robot


def summary_lines(robot: Robot) -> list[str]:
    """What `safemotion model` prints: angles in degrees, lengths in m, the CoM in the right sole frame."""
    z = np.zeros((1, len(robot.leg_joints)))
    com = Evaluator.build(robot, "right", native=False).pointwise(z, z, z)["com"][0]
    lines = [
        f"robot        {robot.name}  ({robot.urdf_path})",
        f"mass         {robot.mass:.4f} kg",
        f"CoM at rest  ({com[0]:+.4f}, {com[1]:+.4f}, {com[2]:+.4f}) m in the right sole frame",
        f"friction mu  {robot.mu}",
        f"{'joint':<16}{'q_min°':>9}{'q_max°':>9}{'dq_max rad/s':>14}{'tau_max N·m':>13}",
    ]
    for j in robot.leg_joints:
        lim = robot.limits[j]
        lines.append(
            f"{j:<16}{math.degrees(lim['q_min']):>9.1f}{math.degrees(lim['q_max']):>9.1f}"
            f"{lim['dq_max']:>14.2f}{lim['tau_max']:>13.2f}"
        )
    for foot, sole in robot.soles.items():
        (x0, x1), (y0, y1) = sole["x"], sole["y"]
        lines.append(
            f"sole {foot:<6}  frame {sole['frame']}: x [{x0:+.4f}, {x1:+.4f}] m, y [{y0:+.4f}, {y1:+.4f}] m"
        )
    if robot.fixed_joints:
        fixed = ", ".join(f"{k}={math.degrees(v):.1f}°" for k, v in robot.fixed_joints.items())
        lines.append(f"held fixed   {fixed}")
    return lines
