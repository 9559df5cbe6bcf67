"""Build the HOAP-3 URDF shipped with safemotion from the public numbers in shared/data/hoap3.md.

Run: python tools/build_hoap3_urdf.py > src/safemotion/robot/data/hoap3.urdf

Every link frame is parallel to the world frame at the zero posture (x forward, y left, z up), so a
link's CoM and inertia in the URDF are the source's values rotated into world axes: CoM = O·R·c,
inertia = (O·R)·I·(O·R)ᵀ, with O the source's joint-frame orientation and R its per-link rotation.
"""

from __future__ import annotations

import math

import numpy as np

MM = 1e-3
KGMM2 = 1e-6
DEG = math.pi / 180

O_YAW = np.eye(3)
O_ROLL = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]])
O_PITCH = np.array([[0, -1, 0], [0, 0, 1], [-1, 0, 0]])
O_ANKLE_ROLL = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]])
R_HIP = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]])
R_LEG = np.array([[-1, 0, 0], [0, -1, 0], [0, 0, 1]])

# (link, joint, axis, O, R, mass kg, c mm right, c mm left, inertia kg·mm² right: xx xy xz yy yz zz)
LEG_LINKS = [
    (
        "hip_yaw_link",
        "hip_yaw",
        "0 0 1",
        O_YAW,
        R_HIP,
        0.0587,
        (-3.015, -2.2399, 33.5846),
        (3.00449, -2.25088, 33.5846),
        (59.8251, 0.407692, 5.70458, 43.2046, -2.93763, 29.5761),
    ),
    (
        "hip_roll_link",
        "hip_roll",
        "1 0 0",
        O_ROLL,
        R_HIP,
        0.210,
        (-2.72697, 1.13482, 2.37780),
        (-2.71179, -1.24723, 2.38665),
        (69.4143, -0.893597, 0.450011, 58.7096, 0.513879, 54.7365),
    ),
    (
        "thigh",
        "hip_pitch",
        "0 1 0",
        O_PITCH,
        R_LEG,
        0.519,
        (-69.8208, 6.16508, -3.26392),
        (-69.9224, 6.27642, 3.31502),
        (333.437, -10.4660, 28.6176, 715.435, -18.5334, 669.659),
    ),
    (
        "shin",
        "knee",
        "0 1 0",
        O_PITCH,
        R_LEG,
        0.328,
        (-50.8521, 5.36785, -4.69750),
        (-50.8386, 5.37031, 4.87773),
        (214.004, -26.3054, -15.2711, 334.738, -9.48167, 273.483),
    ),
    (
        "ankle_pitch_link",
        "ankle_pitch",
        "0 1 0",
        O_PITCH,
        R_LEG,
        0.195,
        (2.93669, 3.66853, -1.33746),
        (2.92057, 3.69219, 1.19731),
        (63.5459, 0.296980, -0.585740, 52.9750, -0.954911, 52.7906),
    ),
    (
        "foot",
        "ankle_roll",
        "1 0 0",
        O_ANKLE_ROLL,
        R_LEG,
        0.154,
        (-29.2236, 3.24167, 8.27642),
        (-29.2236, -3.34620, 8.27642),
        (219.262, 3.30179, 16.3411, 178.310, -3.47988, 82.0349),
    ),
]
# Joint origin of each leg joint relative to the previous one (mm); hip yaw is relative to the pelvis.
LEG_OFFSETS = {
    "hip_yaw": None,
    "hip_roll": (0, 0, 0),
    "hip_pitch": (0, 0, 0),
    "knee": (0, 0, -105),
    "ankle_pitch": (0, 0, -105),
    "ankle_roll": (0, 0, 0),
}
# Limits (deg) [S]; right leg first, left leg second.  Torque: the larger of the two [S] values = [OR].
LEG_LIMITS = {
    "hip_yaw": ((-91, 31), (-31, 91), 3.0),
    "hip_roll": ((-31, 21), (-21, 31), 4.5),
    "hip_pitch": ((-82, 71), (-82, 71), 3.0),
    "knee": ((-1, 130), (-1, 130), 4.5),
    "ankle_pitch": ((-61, 61), (-61, 61), 4.5),
    "ankle_roll": ((-25, 25), (-25, 25), 3.0),
}
SPEED_LIMIT = 5.0  # rad/s, see header
MIRROR = np.diag([1.0, -1.0, 1.0])


def inertia_matrix(xx, xy, xz, yy, yz, zz):
    return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


def fmt(v, scale=1.0):
    return " ".join(f"{x * scale:.9g}" for x in v)


def inertial(mass, com_m, inertia_kgm2):
    i = inertia_kgm2
    return (
        f'    <inertial>\n      <origin xyz="{fmt(com_m)}" rpy="0 0 0"/>\n'
        f'      <mass value="{mass:.9g}"/>\n'
        f'      <inertia ixx="{i[0, 0]:.9g}" ixy="{i[0, 1]:.9g}" ixz="{i[0, 2]:.9g}" '
        f'iyy="{i[1, 1]:.9g}" iyz="{i[1, 2]:.9g}" izz="{i[2, 2]:.9g}"/>\n    </inertial>\n'
    )


def shape(kind, xyz_m, size_m):
    """Visual and collision elements of one simple shape: ("box", centre, (x, y, z) sizes),
    ("cylinder", centre, (radius, length)) along z, or ("sphere", centre, (radius,)) — metres."""
    if kind == "box":
        geometry = f'<box size="{fmt(size_m)}"/>'
    elif kind == "cylinder":
        geometry = f'<cylinder radius="{size_m[0]:.9g}" length="{size_m[1]:.9g}"/>'
    else:
        geometry = f'<sphere radius="{size_m[0]:.9g}"/>'
    origin = f'<origin xyz="{fmt(xyz_m)}" rpy="0 0 0"/>'
    return "".join(
        f"    <{tag}>\n      {origin}\n      <geometry>{geometry}</geometry>\n    </{tag}>\n"
        for tag in ("visual", "collision")
    )


def segment(child_offset_m, radius=0.022):
    """A cylinder from a link's origin to its child joint (a sphere when they coincide)."""
    offset = np.asarray(child_offset_m, float)
    length = float(np.linalg.norm(offset))
    if length < 1e-9:
        return [("sphere", (0, 0, 0), (radius,))]
    return [("cylinder", offset / 2, (radius, length))]  # every offset here is vertical


def link(name, mass=None, com_m=None, inertia_kgm2=None, comment="", shapes=()):
    body = inertial(mass, com_m, inertia_kgm2) if mass is not None else ""
    body += "".join(shape(*sh) for sh in shapes)
    note = f"  <!-- {comment} -->\n" if comment else ""
    return f'{note}  <link name="{name}">\n{body}  </link>\n'


def joint(name, parent, child, xyz_m, axis=None, lower=0.0, upper=0.0, effort=0.0, velocity=0.0):
    if axis is None:
        return (
            f'  <joint name="{name}" type="fixed">\n    <parent link="{parent}"/>\n'
            f'    <child link="{child}"/>\n    <origin xyz="{fmt(xyz_m)}" rpy="0 0 0"/>\n  </joint>\n'
        )
    return (
        f'  <joint name="{name}" type="revolute">\n    <parent link="{parent}"/>\n'
        f'    <child link="{child}"/>\n    <origin xyz="{fmt(xyz_m)}" rpy="0 0 0"/>\n'
        f'    <axis xyz="{axis}"/>\n'
        f'    <limit lower="{lower:.9g}" upper="{upper:.9g}" effort="{effort:.9g}" '
        f'velocity="{velocity:.9g}"/>\n'
        f"  </joint>\n"
    )


def rod(mass, length_m, radius_m=0.02):
    """Inertia (kg·m²) of a uniform vertical rod of the given length and radius, about its CoM."""
    ixx = mass * (3 * radius_m**2 + length_m**2) / 12
    return np.diag([ixx, ixx, mass * radius_m**2 / 2])


def leg(side: str) -> str:
    right = side == "r"
    sign = -1 if right else 1
    out = []
    parent = "base_link"
    names = [row[1] for row in LEG_LINKS]
    for index, (name, jname, axis, o, r, mass, c_right, c_left, inertia) in enumerate(LEG_LINKS):
        c = np.array(c_right if right else c_left)
        rot = o @ r
        com = rot @ c * MM
        inertia_world = rot @ inertia_matrix(*inertia) @ rot.T * KGMM2
        if not right:
            inertia_world = MIRROR @ inertia_world @ MIRROR  # [S]: left = right with off-diagonals mirrored
        offset = LEG_OFFSETS[jname]
        xyz = np.array((-35, sign * 39, -55) if offset is None else offset) * MM
        lim_r, lim_l, tau = LEG_LIMITS[jname]
        lo, hi = lim_r if right else lim_l
        child = f"{side}_{name}"
        if index + 1 < len(names):
            shapes = segment(np.array(LEG_OFFSETS[names[index + 1]]) * MM)
        else:  # the foot: a block from the ankle axes down to the sole
            shapes = [("box", (0.014, sign * 0.005, -0.020), (0.108, 0.073, 0.040))]
        out.append(link(child, mass, com, inertia_world, shapes=shapes))
        out.append(joint(f"{side}_{jname}", parent, child, xyz, axis, lo * DEG, hi * DEG, tau, SPEED_LIMIT))
        parent = child
    out.append(
        link(
            f"{side}_sole",
            comment="sole frame: on the ground, below the ankle axes (40 mm); "
            "the sole plate (108 x 73 mm, 4 mm thick) above it",
            shapes=[("box", (0.014, sign * 0.005, 0.002), (0.108, 0.073, 0.004))],
        )
    )
    out.append(joint(f"{side}_sole_joint", parent, f"{side}_sole", np.array((0, 0, -40)) * MM))
    return "".join(out)


def arm(side: str) -> str:
    sign = -1 if side == "r" else 1
    pieces = [  # (joint, axis, origin mm, link, mass kg, com mm, rod length mm, limits deg)
        ("shoulder_pitch", "0 1 0", (-35, sign * 111, 125), "shoulder", 0.210, (0, 0, 0), 40, (-90, 90)),
        ("shoulder_roll", "1 0 0", (0, 0, 0), "upper_arm", 0.234, (0, 0, -55.5), 111, (-90, 90)),
        ("elbow", "0 1 0", (0, 0, -111), "forearm", 0.1965, (0, 0, -55.5), 111, (-115, 0)),
        ("wrist", None, (0, 0, -111), "hand", 0.216, (0, 0, -50), 100, None),
    ]
    out, parent = [], "torso"
    for jname, axis, xyz, lname, mass, com, length, lim in pieces:
        child = f"{side}_{lname}"
        out.append(
            link(
                child,
                mass,
                np.array(com) * MM,
                rod(mass, length * MM),
                shapes=[("cylinder", (0, 0, -length * MM / 2), (0.02, length * MM))],
            )
        )
        lo, hi = lim if lim else (0, 0)
        out.append(
            joint(
                f"{side}_{jname}",
                parent,
                child,
                np.array(xyz) * MM,
                axis,
                lo * DEG,
                hi * DEG,
                3.0,
                SPEED_LIMIT,
            )
        )
        parent = child
    return "".join(out)


HEADER = """<?xml version="1.0"?>
<!--
  HOAP-3 (Fujitsu) for safemotion, generated by tools/build_hoap3_urdf.py from shared/data/hoap3.md.
  Units: SI.  Frames: every link frame is parallel to the world at the zero posture (x forward, y left,
  z up); every joint axis is a world axis; positive angles are right-handed about that axis
  (knee > 0 flexes; hip pitch < 0 swings the leg forward; this is the package's sign convention, the
  source [S] uses per-joint encoder signs).

  Sources:
  [S]  MATLAB model hoap3_structure.m: joint origins, axes, limits, torques, masses, CoMs, inertias.
  [L]  rokv/hoap-sl LinkParametersSim.cf (same masses/CoMs/inertias as [S]).
  [SL] mmmatjaz/SL-hoap3 SL_user.h, hoap3.dyn: lengths, foot size, chain, axes.
  [CH] chili-epfl/hoap3_description hoap3.urdf: shoulder and head placement (kinematics only).
  [OR] miguelgfierro/hoap3_movement_simulation hoap3.robot.xml: maxtorque = the larger [S] value.

  Legs [S], [SL]: hip centre at (-35, -/+39, -55) mm from the waist-pitch joint (right leg at -y); hip yaw,
  roll, pitch axes meet at the hip centre; thigh 105, shin 105, ankle to sole 40 mm.  Masses, CoMs and
  inertias: [S] right leg, CoM = O.R.c and inertia (O.R).I.(O.R)^T; left leg CoMs from [S], left inertias
  = right inertias mirrored in y (the [S] left values are the same up to mirrored off-diagonal signs).
  Position limits: [S] right/left.  Torque limits: the larger of the two [S] values ([OR]'s maxtorque).
  Speed limit: no credible public figure exists ([CH] 100, [OR] 35, Webots 5 rad/s are placeholders);
  ASSUMPTION: 5 rad/s for every joint (Webots HOAP-2 maxVelocity, in line with hobby-class servos at
  ~0.2 s/60 deg).  It is configurable: safemotion.load_robot("hoap3", dq_max=...).
  Soles (safemotion's robot registry, [SL]): x in [-40, 68] mm, y in [-41.5, 31.5] (right) and
  [-31.5, 41.5] (left) mm about the ankle axis, on the ground 40 mm below it.

  Upper body: pelvis 0.417 kg [S] (frame at the waist-pitch joint, R = diag(1,-1,-1), O = I);
  torso ("body") 3.26 kg [S]; ASSUMPTION: its CoM (-49.489, 0.893, 84.174) mm is measured from the
  waist-pitch joint (not from a frame 35 mm behind it: that would put the standing CoM behind the
  heels); its inertia is taken in world axes with off-diagonals (xy, xz, yz).  Arms 0.8565 kg each [S]
  (0.210, 0.234, 0.1965, 0.216 kg); shoulders at (-35, -/+111, 125) mm from the waist joint [CH];
  ASSUMPTION: links as uniform rods hanging straight down (111 / 111 mm [S], hand 100 mm).  Head
  0.071 + 0.412 kg [S]; pan axis at (-35, 0, 125) mm, tilt 103 mm above it and 15 mm forward [CH];
  ASSUMPTION: CoMs 50 and 40 mm above these axes.  Total 8.8024 kg.
  Upper-body joints are revolute here; safemotion holds them fixed at robot.fixed_joints (default 0).
  Geometry (visual = collision, for viewers and other simulators; safemotion's own physics replay uses only
  the sole boxes): ASSUMPTION, simple shapes sized from the link data — leg segments as 22 mm cylinders
  between joints, feet as 108 x 73 x 40 mm blocks, a 4 mm sole plate on each sole frame (the documented
  sole rectangle), arms as 20 mm rods, boxes for pelvis, torso and head.
-->
<robot name="hoap3">
"""


def main() -> str:
    pelvis_r = np.diag([1.0, -1.0, -1.0])
    pelvis_i = pelvis_r @ inertia_matrix(660.777, 6.74647, 4.93444, 642.117, -1.51777, 170.178) @ pelvis_r.T
    body_i = inertia_matrix(12195, 295.479, 684.001, 17564, 145.795, 15671)
    parts = [HEADER]
    parts.append(
        link(
            "base_link",
            0.417,
            pelvis_r @ np.array((-32.2707, 11.1375, -0.329172)) * MM,
            pelvis_i * KGMM2,
            "pelvis; frame at the waist-pitch joint, 305 mm above the soles",
            shapes=[("box", (-0.035, 0, -0.030), (0.070, 0.130, 0.060))],
        )
    )
    parts.append(
        link(
            "torso",
            3.26,
            np.array((-49.489, 0.892912, 84.1741)) * MM,
            body_i * KGMM2,
            shapes=[("box", (-0.045, 0, 0.070), (0.090, 0.180, 0.140))],
        )
    )
    parts.append(
        joint("waist_pitch", "base_link", "torso", (0, 0, 0), "0 1 0", -1 * DEG, 90 * DEG, 4.5, SPEED_LIMIT)
    )
    parts.append(
        link(
            "neck",
            0.071,
            np.array((0, 0, 50)) * MM,
            rod(0.071, 0.05),
            shapes=[("cylinder", (0, 0, 0.05), (0.015, 0.10))],
        )
    )
    parts.append(
        joint(
            "head_pan",
            "torso",
            "neck",
            np.array((-35, 0, 125)) * MM,
            "0 0 1",
            -60 * DEG,
            60 * DEG,
            1.0,
            SPEED_LIMIT,
        )
    )
    parts.append(
        link(
            "head",
            0.412,
            np.array((0, 0, 40)) * MM,
            rod(0.412, 0.08, 0.04),
            shapes=[("box", (0, 0, 0.040), (0.090, 0.090, 0.080))],
        )
    )
    parts.append(
        joint(
            "head_tilt",
            "neck",
            "head",
            np.array((15, 0, 103)) * MM,
            "0 1 0",
            -15 * DEG,
            45 * DEG,
            1.0,
            SPEED_LIMIT,
        )
    )
    parts += [arm("r"), arm("l"), leg("r"), leg("l"), "</robot>\n"]
    return "".join(parts)


if __name__ == "__main__":
    print(main(), end="")
