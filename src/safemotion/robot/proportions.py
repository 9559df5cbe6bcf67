"""A robot's size relative to HOAP-3, the robot the thesis's numbers were chosen for (Table 6.1's step
lengths and gaps, the clearances, the pelvis heights, the durations): every such number is HOAP-3's times
the ratio of the matching length, so HOAP-3's stay exactly what they are.

Lengths (m) are measured on the model in its zero posture, in the right sole's frame: the leg from the
highest joint origin of the right leg (a hip axis) down to the sole plane; the sole's rectangle (its
length along x, width along y).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from safemotion.robot.load import Robot

# HOAP-3 (robot/data/hoap3.urdf, docs/SPEC.md): hip axes 0.25 m above the sole; sole 108 × 73 mm
HOAP3_LEG_M = 0.25
HOAP3_SOLE_LENGTH_M = 0.108
HOAP3_SOLE_WIDTH_M = 0.073
RATIO_DIGITS = 9  # ratios rounded: HOAP-3's model gives exactly 1.0 whatever its last bits


@dataclass(frozen=True)
class Proportions:
    """The robot's leg and sole (m) and their ratios to HOAP-3's (exactly 1.0 for HOAP-3)."""

    leg_m: float
    sole_length_m: float
    sole_width_m: float

    @property
    def leg(self) -> float:
        """Scales lengths of the gait: step lengths, clearances, pelvis heights."""
        return round(self.leg_m / HOAP3_LEG_M, RATIO_DIGITS)

    @property
    def length(self) -> float:
        """Scales the room a foot needs beside the other: the gap between the soles (a turned foot's corners,
        the bulge of its self-collision cylinder, grow with the sole's length)."""
        return round(self.sole_length_m / HOAP3_SOLE_LENGTH_M, RATIO_DIGITS)

    @property
    def width(self) -> float:
        """Scales the CoM's margin inside a sole (its half-width bounds it)."""
        return round(self.sole_width_m / HOAP3_SOLE_WIDTH_M, RATIO_DIGITS)

    @property
    def time(self) -> float:
        """Scales durations: a pendulum's period grows as √(length)."""
        return round(float(np.sqrt(self.leg)), RATIO_DIGITS)


def proportions(robot: Robot) -> Proportions:
    """`robot`'s leg (hip to sole plane, zero posture) and right sole (module docstring)."""
    model = robot.pin_model
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    frame = model.frames[model.getFrameId(robot.sole_frame("right"))]
    sole = data.oMf[model.getFrameId(robot.sole_frame("right"))]
    chain = set(model.supports[frame.parentJoint]) & {model.getJointId(j) for j in robot.leg_joints}
    leg = max(float(sole.actInv(data.oMi[j].translation)[2]) for j in chain)  # the hip's highest axis
    (x0, x1), (y0, y1) = robot.soles["right"]["x"], robot.soles["right"]["y"]
    return Proportions(leg, float(x1 - x0), float(y1 - y0))
