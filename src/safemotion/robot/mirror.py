"""The left-right mirror image of a leg posture: which joint is whose twin, and with which sign.

Found from the robot's own kinematics, not from naming conventions alone: a joint's twin is the joint of the
other leg whose name differs by the side ("r_"/"l_", "right"/"left", …), and its sign the one that makes
the twin's sole pose the mirror image (through the pelvis's sagittal plane, y → −y) of the joint's own,
checked joint by joint and then on a random posture (both soles, 1e-9 m and rad). A robot that is not
left-right symmetric gets an error saying which joint breaks the symmetry.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from safemotion.errors import InvalidInput
from safemotion.robot.load import Robot

SIDE_TOKENS = (("r_", "l_"), ("R_", "L_"), ("right", "left"), ("Right", "Left"), ("_r", "_l"), ("_R", "_L"))
REFLECT = np.diag([1.0, -1.0, 1.0])  # y → −y, in the pelvis frame
TOLERANCE = 1e-9


@dataclass(frozen=True)
class Mirror:
    """q_mirror = signs · q[twin] (leg_joints order): the posture seen in a mirror, the feet swapped."""

    twin: np.ndarray  # (n,) index of each joint's twin
    signs: np.ndarray  # (n,) ±1

    def __call__(self, q: np.ndarray) -> np.ndarray:
        """Mirror of q (n,) or of rows (n, k): angles, speeds, accelerations, control points alike."""
        q = np.asarray(q, float)
        return self.signs.reshape((-1,) + (1,) * (q.ndim - 1)) * q[self.twin]


def _partner(name: str, names: tuple[str, ...]) -> str:
    for a, b in SIDE_TOKENS:
        for x, y in ((a, b), (b, a)):
            if x in name and name.replace(x, y, 1) in names:
                return name.replace(x, y, 1)
    raise InvalidInput(f"joint {name!r} has no twin on the other leg (names differing by the side: r_/l_, …)")


def _soles(robot: Robot, q_legs: np.ndarray) -> dict[str, pin.SE3]:
    """Both sole frames' placements in the root (pelvis) frame for leg angles q_legs (rad)."""
    model = robot.pin_model
    data = model.createData()
    q = pin.neutral(model)
    for name, value in zip(robot.leg_joints, q_legs):
        q[model.joints[model.getJointId(name)].idx_q] = value
    pin.framesForwardKinematics(model, data, q)
    root = data.oMi[1]
    return {f: root.inverse() * data.oMf[model.getFrameId(robot.sole_frame(f))] for f in ("right", "left")}


def _mirrored(a: pin.SE3, b: pin.SE3) -> float:
    """How far placement b is from the mirror image of a (m + rad)."""
    rot = REFLECT @ a.rotation @ REFLECT
    return float(np.abs(REFLECT @ a.translation - b.translation).max() + np.abs(rot - b.rotation).max())


def mirror(robot: Robot) -> Mirror:
    """The robot's mirror map (module docstring); InvalidInput if it is not left-right symmetric."""
    names = tuple(robot.leg_joints)
    n = len(names)
    twin = np.array([names.index(_partner(j, names)) for j in names])
    signs = np.ones(n)
    for i in range(n):
        q = np.zeros(n)
        q[i] = 0.3
        soles = _soles(robot, q)
        errors = {}
        for s in (1.0, -1.0):
            p = np.zeros(n)
            p[twin[i]] = s * 0.3
            other = _soles(robot, p)
            errors[s] = _mirrored(soles["right"], other["left"]) + _mirrored(soles["left"], other["right"])
        signs[i] = min(errors, key=errors.get)
        if errors[signs[i]] > TOLERANCE:
            raise InvalidInput(
                f"robot {robot.name!r} is not left-right symmetric: joint {names[i]!r} moves its sole "
                f"{errors[signs[i]]:.3g} m/rad away from the mirror image of its twin {names[twin[i]]!r}"
            )
    result = Mirror(twin, signs)
    q = np.random.default_rng(0).uniform(-0.3, 0.3, n)
    a, b = _soles(robot, q), _soles(robot, result(q))
    if _mirrored(a["right"], b["left"]) + _mirrored(a["left"], b["right"]) > 10 * TOLERANCE:
        raise InvalidInput(f"robot {robot.name!r} is not left-right symmetric (its legs' chains differ)")
    return result
