"""The bundled robots (docs/DESIGN.md, decision 12): per robot its URDF, leg joints, soles, named postures
(by joint name), step library and kick atlas. `load_robot(name)` reads its spec here, and no code outside
`robot/` tests a robot's name: it asks the robot (`Robot.spec`, `Robot.posture`).

Files are named `"<root>:<relative path>"`: root `package` (shipped in `safemotion`, found by
`importlib.resources`, the one way the package finds its data) or `example-robot-data` (its robot files,
under `site-packages/cmeel.prefix/share/example-robot-data/robots/`: where G1's and Talos's URDFs come from).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

from safemotion.errors import InvalidInput

EXAMPLE_ROBOT_DATA = Path("cmeel.prefix", "share", "example-robot-data", "robots")


def locate(where: str) -> Path:
    """The file or folder `"<root>:<relative path>"` names (module docstring)."""
    root, _, rel = where.partition(":")
    if root == "package":
        return Path(str(resources.files("safemotion").joinpath(*rel.split("/"))))
    if root == "example-robot-data":
        for entry in sys.path:
            if (Path(entry) / EXAMPLE_ROBOT_DATA / rel).exists():
                return Path(entry) / EXAMPLE_ROBOT_DATA / rel
        raise InvalidInput(f"{rel!r} not found in example-robot-data (pip install example-robot-data)")
    raise InvalidInput(f"unknown file root {root!r} in {where!r}; expected 'package' or 'example-robot-data'")


@dataclass(frozen=True)
class RobotSpec:
    """A bundled robot. `urdf_file`, `library_folder`, `atlas_file`: where its files are (`locate`);
    `soles[foot]`: {"frame", "x": (min, max), "y": (min, max)[, "offset": (dx, dy, dz)]} (m, sole frame;
    `robot/soles.py`); `fixed_joints`: the non-leg joints held at an angle other than 0 rad; `postures[name]`:
    {leg joint: angle (rad)}, the joints not named at 0 rad ("stand", "lean_right", "lean_left": the CoM
    over that sole); `pelvis_tilt_max`, `pelvis_drop_max`: the bounds of `tasks.walk.pelvis_steady` on its
    library's motions."""

    name: str
    urdf_file: str
    leg_joints: tuple[str, ...]
    soles: Mapping[str, Mapping[str, object]]
    mu: float = 0.5  # friction coefficient
    motor_coefficient: float = 0.1  # R/(K_em K_r)² of the electric power model (docs/SPEC.md §3.3)
    collision_radius: float = 0.2  # m, each foot's self-collision cylinder (docs/SPEC.md §3.7)
    postures: Mapping[str, Mapping[str, float]] = field(default_factory=dict)
    fixed_joints: Mapping[str, float] = field(default_factory=dict)  # held joints (rad); others at 0
    # a library swing or transfer may plan the pelvis at most this far from upright (rad) and this far below
    # its lower end (m) (`tasks.walk.pelvis_steady`; None: unbounded)
    pelvis_tilt_max: float | None = None
    pelvis_drop_max: float | None = None
    # a library swing's touchdown: every sole corner at least this × the sole origin's horizontal distance to
    # its landing above the floor at τ = 0.9 and 0.95 (`tasks.walk.touchdown_approach`; None: free). Free, the
    # duration-optimal swings skim the floor (the sole within a few mm of it while up to 12 mm of horizontal
    # travel remain), touch down 13-47 ms early and slide in: in MuJoCo HOAP-3's L2-R4 1.6 mm, G1's R1-L3
    # 2.8 mm while loaded. At a slope of 1 (the last approach at ≥ 45°) they slide 0.08 and 0.10 mm; HOAP-3's
    # step takes no longer, G1's 7 % longer.
    touchdown_slope: float | None = 1.0
    library_folder: str | None = None
    atlas_file: str | None = None
    # Where its kick atlas build starts and what it covers (`replan.kick.atlas_layout`): {"x_m": (first,
    # step, count), "h_m": (first, step, count), "rectangle": ((x0, x1), (h0, h1))}, m; None: HOAP-3's
    # layout scaled by the leg ratio
    kick_atlas_layout: Mapping[str, tuple] | None = None

    @property
    def urdf(self) -> Path:
        return locate(self.urdf_file)

    @property
    def step_library(self) -> Path | None:
        """The folder of the certified step library shipped for this robot, or None."""
        return None if self.library_folder is None else locate(self.library_folder)

    @property
    def kick_atlas(self) -> Path | None:
        """The kick atlas (JSON) shipped for this robot, or None."""
        return None if self.atlas_file is None else locate(self.atlas_file)

    def defaults(self) -> dict:
        """The `load_robot` keywords this spec fills in."""
        return {
            "leg_joints": self.leg_joints,
            "soles": self.soles,
            "mu": self.mu,
            "motor_coefficient": self.motor_coefficient,
            "collision_radius": self.collision_radius,
            "fixed_joints": self.fixed_joints,
        }

    def posture(self, name: str, leg_joints: tuple[str, ...]) -> tuple[float, ...]:
        """Posture `name` (rad) in the order `leg_joints`; an unknown posture or joint name is an error."""
        if name not in self.postures:
            raise InvalidInput(f"robot {self.name!r} has no posture {name!r}; it has {sorted(self.postures)}")
        angles = self.postures[name]
        unknown = sorted(set(angles) - set(leg_joints))
        if unknown:
            raise InvalidInput(
                f"posture {name!r} of {self.name!r} names {unknown[0]!r}, not a leg joint "
                f"of this model ({list(leg_joints)})"
            )
        return tuple(float(angles.get(j, 0.0)) for j in leg_joints)


def _lean(support: str) -> dict[str, float]:
    """HOAP-3 with the CoM over the `support` sole: hip and ankle roll ±0.2 rad, knees bent 0.3 rad."""
    lean = 0.2 if support == "right" else -0.2
    out = {}
    for side in "rl":
        out.update(
            {
                f"{side}_hip_roll": lean,
                f"{side}_ankle_roll": -lean,
                f"{side}_hip_pitch": -0.15,
                f"{side}_knee": 0.3,
                f"{side}_ankle_pitch": -0.15,
            }
        )
    return out


HOAP3 = RobotSpec(
    name="hoap3",
    urdf_file="package:robot/data/hoap3.urdf",
    leg_joints=tuple(
        f"{s}_{j}"
        for s in "rl"
        for j in ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
    ),
    # [SL]: 108 x 73 mm sole; x about the ankle axis, inner edge 31.5 mm from it.
    soles=MappingProxyType(
        {
            "right": {"frame": "r_sole", "x": (-0.040, 0.068), "y": (-0.0415, 0.0315)},
            "left": {"frame": "l_sole", "x": (-0.040, 0.068), "y": (-0.0315, 0.0415)},
        }
    ),
    mu=0.5,  # not given in the thesis; conservative for a rubber sole on a hard floor
    motor_coefficient=0.1,  # thesis annex A
    collision_radius=0.2,  # thesis §3.7
    postures=MappingProxyType(
        {
            "stand": MappingProxyType({}),
            "lean_right": MappingProxyType(_lean("right")),
            "lean_left": MappingProxyType(_lean("left")),
        }
    ),
    library_folder="package:data/step_library_hoap3",
    atlas_file="package:data/kick_atlas_hoap3.json",
)


def _by_name(angles: Mapping[str, float]) -> Mapping[str, float]:
    return MappingProxyType(dict(angles))


# Unitree G1 (29 dof, rev 1.0; example-robot-data 6.0.0, upstream unitree_ros g1_description). Leg joints
# by function in HOAP-3's order (right leg first; hip yaw, roll, pitch, knee, ankle pitch, roll), so index k
# has the same role on the three robots; the G1's chain itself runs hip pitch → roll → yaw.
G1_LEGS = tuple(
    f"{side}_{j}_joint"
    for side in ("right", "left")
    for j in ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
)
# The URDF has no sole frame. The foot link `*_ankle_roll_link` collides through four spheres of radius
# 5 mm at z = -0.03 m: heel (x = -0.05, y = ±0.025), toe (x = 0.12, y = ±0.03). The sole plane is their
# bottom, z = -0.035 m (the offset); the rectangle is the largest with the full length inside their contact
# trapezoid: x [-0.05, 0.12], y [-0.025, 0.025] (the heel's width).
G1_SOLE = {"x": (-0.05, 0.12), "y": (-0.025, 0.025), "offset": (0.0, 0.0, -0.035)}
# Standing: unitree_rl_gym's G1 default_joint_angles (hip pitch -0.1, knee 0.3, ankle pitch -0.2 rad: the
# soles flat, the pelvis upright).
G1_STAND = {
    f"{s}_{j}_joint": v
    for s in ("right", "left")
    for j, v in (("hip_pitch", -0.1), ("knee", 0.3), ("ankle_pitch", -0.2))
}
# Leaning (the CoM over one sole, both soles on the floor as in "stand", the pelvis as upright as in
# "stand"): HOAP-3's lean (roll ±0.2 rad at hip and ankle) moves the G1's other sole 13 mm and yaws its
# pelvis 0.054 rad (its hip roll comes after hip pitch), with the CoM 9 mm from the sole's edge; and on Talos
# it overshoots the sole's centre by 23 mm. So each lean is solved (Pinocchio kinematics, least squares
# nearest to "stand", then Gauss-Newton on the 11 equalities to 1e-12: the other sole's pose and the pelvis
# orientation as in "stand", the CoM above the support sole's centre), rounded to 1e-6 rad (the CoM within
# 0.5 µm of the centre). Static single-support torques ≤ 0.32 of the URDF limits on G1, ≤ 0.56 on Talos
# (tests/test_robots.py checks the CoM and the torques with Pinocchio).
G1_LEAN = {
    "right": {
        "right_hip_yaw_joint": -0.071547,
        "right_hip_roll_joint": 0.222281,
        "right_hip_pitch_joint": -0.13942,
        "right_knee_joint": 0.302572,
        "right_ankle_pitch_joint": -0.17114,
        "right_ankle_roll_joint": -0.23333,
        "left_hip_yaw_joint": -0.069344,
        "left_hip_roll_joint": 0.222887,
        "left_hip_pitch_joint": -0.129545,
        "left_knee_joint": 0.282024,
        "left_ankle_pitch_joint": -0.160242,
        "left_ankle_roll_joint": -0.233254,
    },
    "left": {
        "right_hip_yaw_joint": 0.069247,
        "right_hip_roll_joint": -0.222572,
        "right_hip_pitch_joint": -0.129541,
        "right_knee_joint": 0.282057,
        "right_ankle_pitch_joint": -0.160258,
        "right_ankle_roll_joint": 0.232925,
        "left_hip_yaw_joint": 0.071443,
        "left_hip_roll_joint": -0.221967,
        "left_hip_pitch_joint": -0.1394,
        "left_knee_joint": 0.302576,
        "left_ankle_pitch_joint": -0.171141,
        "left_ankle_roll_joint": 0.233001,
    },
}

G1 = RobotSpec(
    name="g1",
    urdf_file="example-robot-data:g1_description/urdf/g1_29dof_rev_1_0.urdf",
    leg_joints=G1_LEGS,
    soles=MappingProxyType(
        {
            "right": MappingProxyType({"frame": "right_ankle_roll_link", **G1_SOLE}),
            "left": MappingProxyType({"frame": "left_ankle_roll_link", **G1_SOLE}),
        }
    ),
    mu=0.5,  # as HOAP-3: no value published; conservative for a rubber sole on a hard floor
    # No motor constants in the URDF or example-robot-data: HOAP-3's value. It weights only the electric
    # energy cost (no constraint, no certificate depends on it).
    motor_coefficient=0.1,
    # HOAP-3's thesis radius scaled by sole length (0.2 m × 170 / 108 mm): the conservatism of the
    # cylinder (docs/SPEC.md §3.7) stays the same fraction of the foot (23 mm for both feet here).
    collision_radius=0.315,
    postures=MappingProxyType(
        {
            "stand": _by_name(G1_STAND),
            "lean_right": _by_name(G1_LEAN["right"]),
            "lean_left": _by_name(G1_LEAN["left"]),
        }
    ),
    # Held: waist and arms at the URDF's zero (torso upright, arms hanging); no other posture is published.
    fixed_joints=MappingProxyType({}),
    library_folder="package:data/step_library_g1",
    atlas_file="package:data/kick_atlas_g1.json",
    # Its kick (HOAP-3's × 2.757: ball 16.5 cm, x = 2.76 cm, h = 8.27 cm; replan.kick.atlas_layout): a box
    # (T = 2.49 s) reaches a flat band ≈ ±11 mm in x but only ±1 mm in h (its support-leg faces are held by
    # the CoP's lateral margin on the 5 cm wide sole): centres 1 cm apart in x and 1.5 mm in h cover
    # x ∈ [1.8, 3.8] cm, h ∈ [7.7, 8.9] cm around the default kick; the build fills what is left.
    kick_atlas_layout=MappingProxyType(
        {"x_m": (0.023, 0.010, 2), "h_m": (0.0775, 0.0015, 8), "rectangle": ((0.018, 0.038), (0.077, 0.089))}
    ),
)

# PAL Talos (talos_reduced.urdf, example-robot-data 6.0.0, upstream pal-robotics/talos_robot).
TALOS_LEGS = tuple(f"leg_{side}_{i}_joint" for side in ("right", "left") for i in range(1, 7))
# 20 × 13 cm centred on `*_sole_link` (the and tests/reference.py's value). The URDF's foot
# collision mesh (ankle_X_collision.stl, in the sole frame) has its flat bottom face within x [-0.110,
# 0.099], y [-0.062, 0.062] m and its outline within x [-0.116, 0.105], y ±0.067 m: the rectangle lies in
# the outline and overhangs the flat face by ≤ 3 mm (less than the certificate's default 5 mm CoP inset).
TALOS_SOLE = {"x": (-0.10, 0.10), "y": (-0.065, 0.065)}
# Held joints and standing legs: the "half_sitting" group state of example-robot-data's talos.srdf.
TALOS_HALF_SITTING = {
    "arm_left_1_joint": 0.25847,
    "arm_left_2_joint": 0.173046,
    "arm_left_3_joint": -0.0002,
    "arm_left_4_joint": -0.525366,
    "arm_left_7_joint": 0.1,
    "arm_right_1_joint": -0.25847,
    "arm_right_2_joint": -0.173046,
    "arm_right_3_joint": 0.0002,
    "arm_right_4_joint": -0.525366,
    "arm_right_7_joint": 0.1,
    "torso_2_joint": 0.006761,
}
TALOS_STAND = {
    f"leg_{s}_{i}_joint": v
    for s in ("right", "left")
    for i, v in ((3, -0.411354), (4, 0.859395), (5, -0.448041))
}  # the SRDF's ankle roll (-0.001708 rad on both legs) left at 0: it lifts the left sole 0.29 mm
# Leaning: solved as G1's (see G1_LEAN); right and left differ slightly: the URDF's CoM is 1.2 mm off centre.
TALOS_LEAN = {
    "right": {
        f"leg_{s}_{i}_joint": v
        for s in ("right", "left")
        for i, v in ((2, 0.159607), (3, -0.418105), (4, 0.851747), (5, -0.433641), (6, -0.159607))
    },
    "left": {
        f"leg_{s}_{i}_joint": v
        for s in ("right", "left")
        for i, v in ((2, -0.15499), (3, -0.418323), (4, 0.852187), (5, -0.433864), (6, 0.15499))
    },
}

TALOS = RobotSpec(
    name="talos",
    urdf_file="example-robot-data:talos_data/robots/talos_reduced.urdf",
    leg_joints=TALOS_LEGS,
    soles=MappingProxyType(
        {
            "right": MappingProxyType({"frame": "right_sole_link", **TALOS_SOLE}),
            "left": MappingProxyType({"frame": "left_sole_link", **TALOS_SOLE}),
        }
    ),
    mu=0.5,  # as HOAP-3: no value published; conservative for a rubber sole on a hard floor
    motor_coefficient=0.1,  # as G1: no motor constants published; weights only the energy cost
    collision_radius=0.37,  # HOAP-3's 0.2 m scaled by sole length (200 / 108 mm), as G1
    postures=MappingProxyType(
        {
            "stand": _by_name(TALOS_STAND),
            "lean_right": _by_name(TALOS_LEAN["right"]),
            "lean_left": _by_name(TALOS_LEAN["left"]),
        }
    ),
    # Held at half_sitting (the SRDF above): arms slightly out and bent, torso pitch 0.0068 rad; head,
    # grippers, torso yaw, wrists 5-6 at 0 rad as there.
    fixed_joints=MappingProxyType(TALOS_HALF_SITTING),
    # Its pelvis carries the held torso, arms and head: 55 of its 90 kg. Unbounded, the duration-optimal
    # library plans tilt it up to 21.2° from upright (transfers onto R2 and L2, the swing R2-L1; HOAP-3's
    # and G1's ≤ 14.2°), more than the replay's fall tilt (20°) though MuJoCo tracks them within 0.3°; with
    # the tilt alone bounded, the transfer onto L3 crouched 100.5 mm, more than its fall drop (3 cm × the
    # leg ratio 3.248 = 97 mm). Both bounded at about half the replay's thresholds, 10° and 45 mm, the
    # motions they change take ≤ 7.4 % longer (the transfer onto R2: 1.72 → 1.85 s).
    pelvis_tilt_max=math.radians(10.0),
    pelvis_drop_max=0.045,
    library_folder="package:data/step_library_talos",
)

REGISTRY: Mapping[str, RobotSpec] = MappingProxyType({r.name: r for r in (HOAP3, G1, TALOS)})
DEFAULT = HOAP3.name  # the robot the commands use when none is named


def bundled(name: str) -> RobotSpec:
    """The spec of bundled robot `name`; `InvalidInput` naming the bundled ones otherwise."""
    if name not in REGISTRY:
        raise InvalidInput(f"{name!r} is not a bundled robot ({', '.join(REGISTRY)})")
    return REGISTRY[name]


def default() -> RobotSpec:
    """The spec of the robot the commands use when none is named (HOAP-3)."""
    return REGISTRY[DEFAULT]


def spec_for(name: str, urdf_path: str | Path) -> RobotSpec | None:
    """The bundled spec of a robot called `name` built from `urdf_path`, or None (any other URDF)."""
    spec = REGISTRY.get(name)
    return spec if spec is not None and Path(urdf_path) == spec.urdf else None
