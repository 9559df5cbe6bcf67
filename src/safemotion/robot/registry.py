"""The bundled robots (docs/DESIGN.md, decision 12): per robot its URDF, leg joints, soles, named postures
(by joint name), step library and kick atlas. `load_robot(name)` reads its spec here, and no code outside
`robot/` tests a robot's name: it asks the robot (`Robot.spec`, `Robot.posture`).

Files are named `"<root>:<relative path>"`: root `package` (shipped in `safemotion`, found by
`importlib.resources`, the one way the package finds its data) or `example-robot-data` (its robot files,
under `site-packages/cmeel.prefix/share/example-robot-data/robots/`: where G1's and Talos's URDFs come from).
"""

from __future__ import annotations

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
    `soles[foot]`: {"frame", "x": (min, max), "y": (min, max)} (m, sole frame); `postures[name]`:
    {leg joint: angle (rad)}, the joints not named at 0 rad ("stand", "lean_right", "lean_left": the CoM
    over that sole)."""

    name: str
    urdf_file: str
    leg_joints: tuple[str, ...]
    soles: Mapping[str, Mapping[str, object]]
    mu: float = 0.5  # friction coefficient
    motor_coefficient: float = 0.1  # R/(K_em K_r)² of the electric power model (docs/SPEC.md §3.3)
    collision_radius: float = 0.2  # m, each foot's self-collision cylinder (docs/SPEC.md §3.7)
    postures: Mapping[str, Mapping[str, float]] = field(default_factory=dict)
    library_folder: str | None = None
    atlas_file: str | None = None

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

REGISTRY: Mapping[str, RobotSpec] = MappingProxyType({HOAP3.name: HOAP3})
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
