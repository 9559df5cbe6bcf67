"""Load a humanoid from URDF (Pinocchio parses it) and keep the 12 leg joints; others held fixed."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

import numpy as np
import pinocchio as pin

from safemotion.errors import InvalidInput, InvalidModel, UnknownFrame, UnknownJoint

FEET = ("right", "left")
_REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}


@dataclass(frozen=True)
class Robot:
    """A humanoid ready for planning: immutable description plus the Pinocchio model it came from.

    `limits[j]` holds `q_min`, `q_max` (rad), `dq_max` (rad/s), `tau_max` (N·m) of leg joint j.
    `soles[foot]` holds the sole frame name and the rectangle `x`, `y` (m) in that frame.
    `pin_model` is the floating-base Pinocchio model reduced to the leg joints (others locked at
    `fixed_joints`); it is the reference for every test, not used by the symbolic model.
    """

    name: str
    urdf_path: str
    leg_joints: tuple[str, ...]
    limits: Mapping[str, Mapping[str, float]]
    soles: Mapping[str, Mapping[str, object]]
    fixed_joints: Mapping[str, float]
    mu: float
    motor_coefficient: float  # R/(K_em K_r)^2 of the electric power model, SPEC §3 (V²·s/N²·m²… = 1/Ω·(A/N·m)²)
    collision_radius: float  # m, radius of each foot's self-collision cylinder (SPEC §3)
    pin_model: pin.Model = field(repr=False, compare=False)
    options: Mapping[str, object] = field(default_factory=dict, repr=False, compare=False)  # load_robot keywords given

    @property
    def description(self) -> str | dict:
        """What a motion file records as its `robot`: the bundled name alone, or everything `load_robot` needs
        (`{"urdf": absolute path, "leg_joints", "soles", "mu", "dq_max", "tau_max", …}` or `{"name", …}`)."""
        bundled = self.name in ROBOTS and Path(self.urdf_path) == bundled_urdf(self.name)
        if bundled and not self.options:
            return self.name
        head = {"name": self.name} if bundled else {"urdf": str(Path(self.urdf_path).resolve())}
        if not bundled:
            head.update(leg_joints=list(self.leg_joints),
                        soles={f: {"frame": v["frame"], "x": list(v["x"]), "y": list(v["y"])} for f, v in self.soles.items()})
        return {**head, **{k: (dict(v) if isinstance(v, Mapping) else list(v) if isinstance(v, tuple) else v)
                           for k, v in self.options.items() if k not in ("leg_joints", "soles")}}

    @property
    def mass(self) -> float:
        """Total mass, kg."""
        return float(sum(inertia.mass for inertia in self.pin_model.inertias))

    def limit_array(self, key: str) -> np.ndarray:
        """One limit for every leg joint, in `leg_joints` order (e.g. `limit_array("tau_max")`)."""
        return np.array([self.limits[j][key] for j in self.leg_joints])

    def sole_frame(self, foot: str) -> str:
        return str(self.soles[check_foot(foot)]["frame"])


def check_foot(foot: str) -> str:
    if foot not in FEET:
        raise InvalidInput(f"foot must be 'right' or 'left', got {foot!r}")
    return foot


_HOAP3_LEGS = tuple(f"{s}_{j}" for s in "rl" for j in
                    ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll"))
HOAP3_DEFAULTS = {
    "leg_joints": _HOAP3_LEGS,
    # [SL]: 108 x 73 mm sole; x about the ankle axis, inner edge 31.5 mm from it.
    "soles": {"right": {"frame": "r_sole", "x": (-0.040, 0.068), "y": (-0.0415, 0.0315)},
              "left": {"frame": "l_sole", "x": (-0.040, 0.068), "y": (-0.0315, 0.0415)}},
    # Not given in the thesis; 0.5 is a conservative value for a rubber sole on a hard floor.
    "mu": 0.5,
    "motor_coefficient": 0.1,  # thesis annex A
    "collision_radius": 0.2,  # thesis §3.7
}
ROBOTS = {"hoap3": ("hoap3.urdf", HOAP3_DEFAULTS)}


def robot_from_description(description, base_dir: str | Path = ".", fixed_joints: Mapping[str, float] | None = None):
    """The robot of a motion file's `robot` field: a bundled name, a URDF path, or a description
    {"urdf"|"name": …, "leg_joints", "soles", "mu", "dq_max", "tau_max", "motor_coefficient",
    "collision_radius", "fixed_joints"}. Relative URDF paths resolve against `base_dir` (the file's folder)."""
    if isinstance(description, str):
        if description in ROBOTS:
            return load_robot(description, fixed_joints=fixed_joints or None)
        path = Path(description)
        return load_robot(path if path.is_absolute() else Path(base_dir) / path, fixed_joints=fixed_joints or None)
    if not isinstance(description, Mapping):
        raise InvalidInput(f"robot must be a bundled name, a URDF path or a description object, got {description!r}")
    allowed = {"name", "urdf", "leg_joints", "soles", "mu", "dq_max", "tau_max", "motor_coefficient",
               "collision_radius", "fixed_joints"}
    unknown = set(description) - allowed
    if unknown:
        raise InvalidInput(f"robot description has unknown fields {sorted(unknown)}; expected some of {sorted(allowed)}")
    if ("urdf" in description) == ("name" in description):
        raise InvalidInput("robot description needs exactly one of 'urdf' (a path) or 'name' (a bundled robot)")
    if "urdf" in description:
        path = Path(str(description["urdf"]))
        target = path if path.is_absolute() else Path(base_dir) / path
        if not target.is_file():
            raise InvalidInput(f"robot description: URDF {str(target)!r} not found")
    else:
        target = str(description["name"])
        if target not in ROBOTS:
            raise InvalidInput(f"robot description: {target!r} is not a bundled robot ({', '.join(ROBOTS)})")
    kwargs = {k: v for k, v in description.items() if k not in ("name", "urdf")}
    if fixed_joints:
        kwargs["fixed_joints"] = {**kwargs.get("fixed_joints", {}), **fixed_joints}
    soles = kwargs.get("soles")
    if soles is not None:
        kwargs["soles"] = {f: {**v, "x": tuple(v["x"]), "y": tuple(v["y"])} if isinstance(v, Mapping) else v
                           for f, v in soles.items()}
    return load_robot(target, **kwargs)


def bundled_urdf(name: str) -> Path:
    return Path(str(resources.files("safemotion.robot") / "data" / ROBOTS[name][0]))


def load_robot(name_or_path: str | Path, *, leg_joints: list[str] | tuple[str, ...] | None = None,
               soles: Mapping[str, Mapping[str, object]] | None = None,
               fixed_joints: Mapping[str, float] | None = None, mu: float | None = None,
               dq_max: float | Mapping[str, float] | None = None,
               tau_max: float | Mapping[str, float] | None = None,
               motor_coefficient: float | None = None, collision_radius: float | None = None) -> Robot:
    """Load a bundled robot by name (`"hoap3"`) or any humanoid URDF by path.

    For a URDF path, `leg_joints` (12 names: any order, it becomes the order of every q array) and
    `soles` ({"right"|"left": {"frame", "x": (min, max), "y": (min, max)}}, metres, sole frame) are
    required. Joints other than the legs are held at `fixed_joints` (rad; default 0 clipped into
    their limits). `dq_max`/`tau_max` override the URDF's speed (rad/s) and torque (N·m) limits.
    """
    given = {"leg_joints": leg_joints, "soles": soles, "mu": mu, "dq_max": dq_max, "tau_max": tau_max,
             "motor_coefficient": motor_coefficient, "collision_radius": collision_radius}
    key = str(name_or_path)
    defaults: dict = {}
    if key in ROBOTS:
        path, defaults = bundled_urdf(key), ROBOTS[key][1]
        name = key
    else:
        path = Path(key)
        if not path.is_file():
            raise InvalidInput(f"robot {key!r} is neither a bundled robot ({', '.join(ROBOTS)}) nor a URDF file")
        name = path.stem
    leg_joints = tuple(leg_joints if leg_joints is not None else defaults.get("leg_joints", ()))
    soles = soles if soles is not None else defaults.get("soles")
    if len(leg_joints) != 12 or len(set(leg_joints)) != 12:
        raise InvalidInput(f"leg_joints must be 12 distinct joint names, got {list(leg_joints)!r}")
    if soles is None:
        raise InvalidInput("soles must be given for a URDF: {'right': {'frame': …, 'x': (min, max), 'y': …}, 'left': …}")
    mu = float(defaults.get("mu", 0.5) if mu is None else mu)
    if not (math.isfinite(mu) and mu > 0):
        raise InvalidInput(f"friction coefficient mu must be a positive number, got {mu!r}")
    motor = float(defaults.get("motor_coefficient", 0.1) if motor_coefficient is None else motor_coefficient)
    radius = float(defaults.get("collision_radius", 0.2) if collision_radius is None else collision_radius)

    try:
        full = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    except Exception as exc:  # Pinocchio raises ValueError/RuntimeError with its own text
        raise InvalidModel(f"cannot parse URDF {str(path)!r}: {exc}") from exc
    names = list(full.names)
    for joint in leg_joints:
        if joint not in names:
            raise UnknownJoint(joint, names[2:])
        j = full.getJointId(joint)
        if full.joints[j].shortname() not in _REVOLUTE:
            raise InvalidModel(f"leg joint {joint!r} is a {full.joints[j].shortname()}; only revolute "
                               "joints with limits are supported")
    lock_ids, q_lock, fixed = _locked_posture(full, set(leg_joints), fixed_joints or {})
    model = pin.buildReducedModel(full, lock_ids, q_lock)

    soles_checked = _check_soles(model, soles, radius)
    limits = _limits(model, leg_joints, dq_max, tau_max)
    return Robot(name=name, urdf_path=str(path), leg_joints=leg_joints,
                 limits=MappingProxyType(limits), soles=MappingProxyType(soles_checked),
                 fixed_joints=MappingProxyType(fixed), mu=mu, motor_coefficient=motor,
                 collision_radius=radius, pin_model=model,
                 options=MappingProxyType({k: v for k, v in given.items() if v is not None}))


def _locked_posture(full: pin.Model, legs: set[str], fixed_joints: Mapping[str, float]):
    names = list(full.names)
    for joint in fixed_joints:
        if joint not in names:
            raise UnknownJoint(joint, names[2:])
        if joint in legs:
            raise InvalidInput(f"joint {joint!r} is a leg joint and cannot be held fixed")
    q = pin.neutral(full)
    lock_ids, fixed = [], {}
    for j in range(2, full.njoints):
        joint = names[j]
        if joint in legs:
            continue
        lock_ids.append(j)
        if full.joints[j].nq != 1:
            if joint in fixed_joints:
                raise InvalidInput(f"joint {joint!r} is a {full.joints[j].shortname()}; only 1-dof "
                                   "joints can be set in fixed_joints")
            continue
        idx = full.joints[j].idx_q
        lo, hi = full.lowerPositionLimit[idx], full.upperPositionLimit[idx]
        value = float(fixed_joints.get(joint, min(max(0.0, lo), hi)))
        if not math.isfinite(value):
            raise InvalidInput(f"fixed joint {joint!r} value must be finite, got {value!r}")
        q[idx] = value
        fixed[joint] = value
    return lock_ids, q, fixed


def _check_soles(model: pin.Model, soles: Mapping[str, Mapping[str, object]], radius: float) -> dict:
    out = {}
    frames = [f.name for f in model.frames]
    for foot in FEET:
        if foot not in soles:
            raise InvalidInput(f"soles must describe both feet ('right', 'left'); missing {foot!r}")
        spec = soles[foot]
        frame = str(spec.get("frame", ""))
        if not model.existFrame(frame):
            raise UnknownFrame(frame, frames)
        rect = {}
        for axis in ("x", "y"):
            lo, hi = (float(v) for v in spec.get(axis, (math.nan, math.nan)))
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < 0 < hi):
                raise InvalidInput(f"sole {foot!r} {axis} range must be finite with min < 0 < max (m, sole "
                                   f"frame), got {spec.get(axis)!r}")
            rect[axis] = (lo, hi)
        parent = model.frames[model.getFrameId(frame)].parentJoint
        if parent < 2:
            raise InvalidModel(f"sole frame {frame!r} of the {foot} foot is not carried by a leg joint")
        half_length = (rect["x"][1] - rect["x"][0]) / 2
        if radius <= half_length:
            raise InvalidInput(f"collision_radius {radius} m must exceed half the sole length {half_length} m")
        out[foot] = {"frame": frame, "x": rect["x"], "y": rect["y"]}
    if out["right"]["frame"] == out["left"]["frame"]:
        raise InvalidInput("the right and left soles must be different frames")
    return out


def _limits(model: pin.Model, leg_joints, dq_max, tau_max) -> dict:
    def override(value, joint, key):
        if value is None:
            return None
        v = value[joint] if isinstance(value, Mapping) else value
        v = float(v)
        if not (math.isfinite(v) and v > 0):
            raise InvalidInput(f"{key} for {joint!r} must be a positive number, got {v!r}")
        return v

    limits = {}
    for joint in leg_joints:
        j = model.getJointId(joint)
        iq, iv = model.joints[j].idx_q, model.joints[j].idx_v
        lim = {"q_min": float(model.lowerPositionLimit[iq]), "q_max": float(model.upperPositionLimit[iq]),
               "dq_max": override(dq_max, joint, "dq_max") or float(model.velocityLimit[iv]),
               "tau_max": override(tau_max, joint, "tau_max") or float(model.effortLimit[iv])}
        for key, v in lim.items():
            if not math.isfinite(v) or (key in ("dq_max", "tau_max") and v <= 0):
                raise InvalidModel(f"joint {joint!r} has no usable {key} ({v}); give it in the URDF or "
                                   f"as load_robot({key}=…)")
        if lim["q_min"] >= lim["q_max"]:
            raise InvalidModel(f"joint {joint!r} position limits [{lim['q_min']}, {lim['q_max']}] are empty")
        limits[joint] = MappingProxyType(lim)
    return limits
