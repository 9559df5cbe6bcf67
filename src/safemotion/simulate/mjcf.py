"""An MJCF (MuJoCo) model of a robot, written from its Pinocchio model: free base, the 12 leg hinges, the
rest of the body welded at `robot.fixed_joints`, a thin collision box under each sole, a floor.

Bodies, joint placements, axes and inertias come from `robot.pin_model` (the URDF reduced to the leg
joints), so the physics model has the planner's masses and kinematics but none of its dynamics code:
MuJoCo integrates its own equations with its own contact model. Only the sole boxes touch the floor.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from xml.sax.saxutils import quoteattr

import numpy as np
import pinocchio as pin

from safemotion.errors import InvalidInput
from safemotion.robot.load import FEET, Robot

TIMESTEP_RANGE_S = (1e-5, 1e-2)  # physics step accepted: 0.01 ms … 10 ms (default 0.1 ms)
MU_SCALE_RANGE = (1e-3, 100.0)  # floor friction factor accepted (× the robot's mu)

_AXES = {"JointModelRX": (1, 0, 0), "JointModelRY": (0, 1, 0), "JointModelRZ": (0, 0, 1)}


@dataclass(frozen=True)
class PhysicsOptions:
    """Contact and integration parameters of the replay (SI units).

    timestep_s: physics step; sole_thickness_m: height of each sole's collision box (its bottom face is
    the sole plane); solref: MuJoCo contact (time constant s, damping ratio); impratio: elliptic-cone
    impedance ratio (high: little creep under static friction); mu_scale: floor friction = mu_scale·robot.mu
    (torsional and rolling friction 0: a yaw moment comes only from the corners' sliding friction)."""

    timestep_s: float = 1e-4
    sole_thickness_m: float = 0.004
    solref: tuple[float, float] = (0.002, 1.0)
    impratio: float = 10.0
    mu_scale: float = 1.0

    def __post_init__(self):
        for name, (lo, hi), unit in (
            ("timestep_s", TIMESTEP_RANGE_S, " s"),
            ("mu_scale", MU_SCALE_RANGE, ""),
        ):
            v = getattr(self, name)
            if (
                isinstance(v, bool)
                or not isinstance(v, (int, float))
                or not (math.isfinite(v) and lo <= v <= hi)
            ):
                raise InvalidInput(f"physics {name} must be a number in [{lo:g}, {hi:g}]{unit}, got {v!r}")

    def to_dict(self) -> dict:
        return asdict(self)


def _vec(v) -> str:
    return " ".join(f"{float(x):.12g}" for x in v)


def _quat(rotation: np.ndarray) -> str:
    q = pin.Quaternion(rotation)  # (x, y, z, w) storage
    return _vec([q.w, q.x, q.y, q.z])


def _axis(model: pin.Model, j: int) -> tuple:
    joint = model.joints[j]
    name = joint.shortname()
    if name in _AXES:
        return _AXES[name]
    return tuple(np.asarray(joint.extract().axis).ravel())


def _inertial(inertia: pin.Inertia) -> str:
    i = inertia.inertia
    full = [i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]]
    return f'<inertial pos="{_vec(inertia.lever)}" mass="{inertia.mass:.12g}" fullinertia="{_vec(full)}"/>'


def mjcf(robot: Robot, options: PhysicsOptions = PhysicsOptions()) -> str:
    """The MJCF text of `robot` standing on a floor (the base placed by the caller through qpos)."""
    model = robot.pin_model
    children: dict[int, list[int]] = {}
    for j in range(2, model.njoints):
        children.setdefault(model.parents[j], []).append(j)
    sites = _sole_elements(robot, options)
    mu = options.mu_scale * robot.mu
    motors = [  # torque = input + bias (0 here: a plain motor; the replay sets its PD, `Replay._servo`)
        f'<general name={quoteattr(j)} joint={quoteattr(j)} gainprm="1" biastype="affine" biasprm="0 0 0" '
        f'forcelimited="true" forcerange="{-tau:.9g} {tau:.9g}"/>'
        for j, tau in zip(robot.leg_joints, robot.limit_array("tau_max"))
    ]
    return "\n".join(
        [
            f"<mujoco model={quoteattr(robot.name)}>",
            '  <compiler angle="radian" boundmass="1e-6" boundinertia="1e-10"/>',
            f'  <option timestep="{options.timestep_s:.9g}" integrator="implicitfast" cone="elliptic" '
            f'impratio="{options.impratio:.9g}"/>',
            "  <worldbody>",
            f'    <geom name="floor" type="plane" size="2 2 0.1" contype="0" conaffinity="1" '
            f'friction="{mu:.6g} 0 0" solref="{_vec(options.solref)}"/>',
            *_body(model, 1, "    ", children, sites),
            "  </worldbody>",
            "  <actuator>",
            *[f"    {m}" for m in motors],
            "  </actuator>",
            "</mujoco>",
        ]
    )


def _sole_elements(robot: Robot, options: PhysicsOptions) -> dict[int, list[str]]:
    """Per Pinocchio joint index, the MJCF elements of the soles on its body: a site at each sole frame and
    the sole's collision box (thickness `options.sole_thickness_m`, its bottom face the sole plane), with
    the floor friction mu_scale·robot.mu."""
    model = robot.pin_model
    sole_frames = {robot.sole_frame(f): f for f in FEET}  # the frame in the model (a sole's offset included)
    sites: dict[int, list[str]] = {}
    mu = options.mu_scale * robot.mu
    h = options.sole_thickness_m
    for frame in model.frames:
        if frame.name not in sole_frames:
            continue
        foot = sole_frames[frame.name]
        (x0, x1), (y0, y1) = robot.soles[foot]["x"], robot.soles[foot]["y"]
        placement = frame.placement
        centre = placement.act(np.array([(x0 + x1) / 2, (y0 + y1) / 2, h / 2]))
        sites.setdefault(frame.parentJoint, []).extend(
            [
                f'<site name="{foot}_sole" pos="{_vec(placement.translation)}" '
                f'quat="{_quat(placement.rotation)}" size="0.005"/>',
                f'<geom name="{foot}_sole" type="box" size="{_vec([(x1 - x0) / 2, (y1 - y0) / 2, h / 2])}" '
                f'pos="{_vec(centre)}" quat="{_quat(placement.rotation)}" contype="1" conaffinity="0" '
                f'condim="3" friction="{mu:.6g} 0 0" solref="{_vec(options.solref)}" rgba="0.8 0.3 0.2 1"/>',
            ]
        )
    return sites


def _body(
    model: pin.Model, j: int, indent: str, children: dict[int, list[int]], sites: dict[int, list[str]]
) -> list[str]:
    """The MJCF lines of joint j's body and, nested, its children's: placement (parent frame), inertia,
    a free joint for the base (j = 1), else a hinge about the joint's axis, and its sole elements."""
    placement = model.jointPlacements[j]
    name = model.names[j]
    lines = [
        f'{indent}<body name={quoteattr(name)} pos="{_vec(placement.translation)}" '
        f'quat="{_quat(placement.rotation)}">',
        f"{indent}  {_inertial(model.inertias[j])}",
    ]
    if j == 1:
        lines.append(f'{indent}  <freejoint name="base"/>')
    else:
        lines.append(f'{indent}  <joint name={quoteattr(name)} type="hinge" axis="{_vec(_axis(model, j))}"/>')
    lines += [f"{indent}  {s}" for s in sites.get(j, [])]
    for c in children.get(j, []):
        lines += _body(model, c, indent + "  ", children, sites)
    lines.append(f"{indent}</body>")
    return lines
