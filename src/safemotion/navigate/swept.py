"""The swing sole's swept footprint: rigorous interval enclosures of where the swing sole can be, on the
floor plane, during each of K equal intervals of a swing (support sole frame).

The rows are ±x and ±y of the sole's four corners; the certifier's upper bounds over each interval are
proven (interval tape, branch and bound): every corner lies in [−U(−x), U(x)] × [−U(−y), U(y)] over the
whole interval, so the sole — the convex hull of its corners — does too. The K axis-aligned rectangles
(in the support sole frame) together cover the sole over [0, T]: a footprint no sample can miss.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from safemotion.certify.certificate import Certifier
from safemotion.certify.constraints import ConstraintInfo, sole_corners
from safemotion.robot.load import Robot
from safemotion.robot.workspace import Workspace
from safemotion.trajectory.motion import Motion

TIGHTNESS = 0.02  # of the 1 cm row scale: each bound within 0.2 mm of the true extreme (and never below)


def _certifier(robot: Robot, support: str, n_coefficients: int) -> Certifier:
    """The certifier of the swing sole corners' ±x, ±y (m, support sole frame)."""
    swing = "left" if support == "right" else "right"
    corners = list(sole_corners(robot, swing).values())

    def rows(model, values):
        r = ca.reshape(values["swing_rotation"], 3, 3).T  # stored row-major
        g, infos = [], []
        for i, (cx, cy) in enumerate(corners):
            point = values["swing_position"] + ca.mtimes(r, ca.DM([cx, cy, 0.0]))
            for axis, e in (("x", point[0]), ("y", point[1])):
                g += [e, -e]
                infos += [ConstraintInfo(f"{sign}{axis}{i}", "envelope", 0.01) for sign in "+-"]
        return ca.vertcat(*g), infos

    return Certifier.build(robot, support, n_coefficients, rows=rows)


def swept_footprint(
    robot: Robot, swing: Motion, intervals: int = 16, workspace: Workspace | None = None
) -> np.ndarray:
    """(intervals, 5) rectangles (x, y, yaw = 0, half length, half width), m, in the swing's support sole
    frame: the swing sole lies in rectangle k throughout the k-th of `intervals` equal parts of [0, T].
    The certifier (one per support foot and spline size) is kept in `workspace`."""
    swing = swing.for_robot(robot)
    n_coefficients = swing.trajectory.coefficients.shape[1]
    c = Workspace.of(robot, workspace).cached(
        ("swept.certifier", swing.support, n_coefficients),
        lambda: _certifier(robot, swing.support, n_coefficients),
    )
    cert = c.certify(swing, intervals=intervals, tightness=TIGHTNESS, decide=False)
    u = cert.upper.reshape(4, 2, 2, intervals)  # corner, axis, sign (+, −), interval
    hi = u[:, :, 0, :].max(axis=0)  # (axis, interval)
    lo = (-u[:, :, 1, :]).min(axis=0)
    centre, half = (hi + lo) / 2, (hi - lo) / 2
    return np.c_[centre[0], centre[1], np.zeros(intervals), half[0], half[1]]
