"""Load a humanoid from URDF (Pinocchio parses it) and keep the 12 leg joints; others held fixed."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

import numpy as np
import pinocchio as pin

from safemotion.errors import InvalidInput, InvalidModel, UnknownJoint
from safemotion.io import check_kind, read_document
from safemotion.robot import registry
from safemotion.robot.soles import add_sole_frames, check_soles, sole_model_frame
from safemotion.robot.values import FEET as FEET  # re-exported: the feet, in the order of every loop
from safemotion.robot.values import check_foot, number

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
    motor_coefficient: float  # R/(K_em K_r)², W/(N·m)², of the electric power model (docs/SPEC.md §3.3)
    collision_radius: float  # m, radius of each foot's self-collision cylinder (docs/SPEC.md §3.7)
    pin_model: pin.Model = field(repr=False, compare=False)
    options: Mapping[str, object] = field(
        default_factory=dict, repr=False, compare=False
    )  # load_robot keywords given

    @property
    def description(self) -> str | dict:
        """What a motion file records as its `robot`: the bundled name alone, or everything `load_robot` needs
        (`{"urdf": absolute path, "leg_joints", "soles", "mu", "dq_max", "tau_max", …}` or `{"name", …}`)."""
        bundled = self.spec is not None
        if bundled and not self.options:
            return self.name
        head = {"name": self.name} if bundled else {"urdf": str(Path(self.urdf_path).resolve())}
        if not bundled:
            head.update(
                leg_joints=list(self.leg_joints),
                soles={
                    f: {"frame": v["frame"], "x": list(v["x"]), "y": list(v["y"])}
                    | ({"offset": list(v["offset"])} if "offset" in v else {})
                    for f, v in self.soles.items()
                },
            )
        return {
            **head,
            **{
                k: (dict(v) if isinstance(v, Mapping) else list(v) if isinstance(v, tuple) else v)
                for k, v in self.options.items()
                if k not in ("leg_joints", "soles")
            },
        }

    @property
    def spec(self) -> registry.RobotSpec | None:
        """Its entry in the robot registry when it is a bundled robot (built from that URDF), else None."""
        return registry.spec_for(self.name, self.urdf_path)

    def posture(self, name: str) -> tuple[float, ...] | None:
        """Named posture of a bundled robot (rad, `leg_joints` order; `registry.RobotSpec.postures`), or
        None when it has none by that name."""
        spec = self.spec
        return None if spec is None or name not in spec.postures else spec.posture(name, self.leg_joints)

    @property
    def pelvis_tilt_max(self) -> float | None:
        """The largest tilt (rad) of the pelvis from upright its library's motions may plan
        (`registry.RobotSpec.pelvis_tilt_max`), or None: unbounded (every robot not bundled)."""
        spec = self.spec
        return None if spec is None else spec.pelvis_tilt_max

    @property
    def pelvis_drop_max(self) -> float | None:
        """How far (m) below its height at either end of a library motion its pelvis may go
        (`registry.RobotSpec.pelvis_drop_max`), or None: unbounded (every robot not bundled)."""
        spec = self.spec
        return None if spec is None else spec.pelvis_drop_max

    @property
    def touchdown_slope(self) -> float | None:
        """The least slope of a library swing's last approach (`registry.RobotSpec.touchdown_slope`; a robot
        not bundled: the registry's default), None: free."""
        spec = self.spec
        return registry.RobotSpec.touchdown_slope if spec is None else spec.touchdown_slope

    @property
    def mass(self) -> float:
        """Total mass, kg."""
        return float(sum(inertia.mass for inertia in self.pin_model.inertias))

    def limit_array(self, key: str) -> np.ndarray:
        """One limit for every leg joint, in `leg_joints` order (e.g. `limit_array("tau_max")`)."""
        return np.array([self.limits[j][key] for j in self.leg_joints])

    def visual_geometry(self) -> pin.GeometryModel:
        """The URDF's `<visual>` shapes on `pin_model`; `package://NAME/…` mesh paths resolve in the
        folders above the URDF (as an installed ROS share or example-robot-data lays them out), then in the
        `cmeel.prefix/share` of the Python environment (where pip puts example-robot-data's meshes)."""
        import sys

        folders = [str(p) for p in Path(self.urdf_path).resolve().parents]
        folders += [
            str(Path(e, "cmeel.prefix", "share"))
            for e in sys.path
            if Path(e, "cmeel.prefix", "share").is_dir()
        ]
        try:
            visual = pin.buildGeomFromUrdf(
                self.pin_model, self.urdf_path, pin.GeometryType.VISUAL, package_dirs=folders
            )
        except Exception as exc:  # Pinocchio's own text names the bad element
            raise InvalidModel(f"cannot read the visual geometry of {self.urdf_path!r}: {exc}") from exc
        if not visual.geometryObjects:
            raise InvalidModel(f"{self.urdf_path!r} has no <visual> geometry to draw")
        return visual

    def sole_frame(self, foot: str) -> str:
        """The name of `foot`'s sole frame in `pin_model` (the URDF frame, or the one added for an offset)."""
        return sole_model_frame(foot, self.soles[check_foot(foot)])


_DESCRIPTION_FIELDS = {
    "name",
    "urdf",
    "leg_joints",
    "soles",
    "mu",
    "dq_max",
    "tau_max",
    "motor_coefficient",
    "collision_radius",
    "fixed_joints",
}


def _check_fixed_joints_object(fixed_joints) -> None:
    """Refuse `fixed_joints` unless None or a mapping {joint name: angle (rad)}."""
    if fixed_joints is not None and not isinstance(fixed_joints, Mapping):
        raise InvalidInput(
            f"fixed_joints must be an object {{joint name: angle (rad)}}, got {fixed_joints!r}"
        )


def _description_fields(description: Mapping) -> Mapping:
    """The description without its `format` tag (checked), after checking which fields it has and
    the types of `urdf`, `name`, `soles`, `fixed_joints`."""
    if "format" in description:  # a `safemotion.robot/1` file
        check_kind(dict(description), "robot", "robot description")
        description = {k: v for k, v in description.items() if k != "format"}
    allowed = _DESCRIPTION_FIELDS
    unknown = set(description) - allowed
    if unknown:
        raise InvalidInput(
            f"robot description has unknown fields {sorted(unknown)}; expected some of {sorted(allowed)}"
        )
    if ("urdf" in description) == ("name" in description):
        raise InvalidInput(
            "robot description needs exactly one of 'urdf' (a path) or 'name' (a bundled robot)"
        )
    for key in ("urdf", "name"):
        if key in description and not isinstance(description[key], str):
            raise InvalidInput(f"robot description: {key!r} must be a string, got {description[key]!r}")
    for key in ("soles", "fixed_joints"):
        if description.get(key) is not None and not isinstance(description[key], Mapping):
            raise InvalidInput(
                f"robot description: {key!r} must be an object keyed by "
                f"{'foot' if key == 'soles' else 'joint name'}, got {description[key]!r}"
            )
    return description


def _description_target(description: Mapping, base_dir: str | Path) -> Path | str:
    """What `load_robot` loads: the URDF path (relative ones against `base_dir`, must exist) or the
    bundled robot's name."""
    if "urdf" in description:
        path = Path(str(description["urdf"]))
        target = path if path.is_absolute() else Path(base_dir) / path
        if not target.is_file():
            raise InvalidInput(f"robot description: URDF {str(target)!r} not found")
    else:
        target = str(description["name"])
        if target not in registry.REGISTRY:
            raise InvalidInput(
                f"robot description: {target!r} is not a bundled robot ({', '.join(registry.REGISTRY)})"
            )
    return target


def _description_kwargs(description: Mapping, fixed_joints: Mapping[str, float] | None) -> dict:
    """The `load_robot` keywords of a description: `fixed_joints` merged over the description's (every
    angle checked, even an overridden one), sole ranges given as lists turned into tuples."""
    kwargs = {k: v for k, v in description.items() if k not in ("name", "urdf")}
    for given in (
        description.get("fixed_joints") or {},
        fixed_joints or {},
    ):  # each, even one overridden below
        for joint, value in given.items():
            number(value, f"fixed joint {joint!r} angle (rad)")
    if fixed_joints:
        kwargs["fixed_joints"] = {**kwargs.get("fixed_joints", {}), **fixed_joints}
    soles = kwargs.get("soles")
    if soles is not None:
        kwargs["soles"] = {
            f: {**v, **{a: tuple(v[a]) for a in ("x", "y") if isinstance(v.get(a), list)}}
            if isinstance(v, Mapping)
            else v
            for f, v in soles.items()
        }
    return kwargs


def robot_from_description(
    description, base_dir: str | Path = ".", fixed_joints: Mapping[str, float] | None = None
):
    """The robot of a motion file's `robot` field: a bundled name, a URDF path, or a description
    {"urdf"|"name": …, "leg_joints", "soles", "mu", "dq_max", "tau_max", "motor_coefficient",
    "collision_radius", "fixed_joints"}. Relative URDF paths resolve against `base_dir` (the file's
    folder)."""
    if isinstance(description, str):
        if description in registry.REGISTRY:
            return load_robot(description, fixed_joints=fixed_joints or None)
        path = Path(description)
        return load_robot(
            path if path.is_absolute() else Path(base_dir) / path, fixed_joints=fixed_joints or None
        )
    if not isinstance(description, Mapping):
        raise InvalidInput(
            f"robot must be a bundled name, a URDF path or a description object, got {description!r}"
        )
    _check_fixed_joints_object(fixed_joints)
    description = _description_fields(description)
    target = _description_target(description, base_dir)
    return load_robot(target, **_description_kwargs(description, fixed_joints))


def _urdf_of(name_or_path: str | Path) -> tuple[Path, str, dict]:
    """(URDF path, robot name, the registry's `load_robot` defaults) of a bundled name or a URDF path."""
    key = str(name_or_path)
    if key in registry.REGISTRY:
        spec = registry.bundled(key)
        return spec.urdf, key, spec.defaults()
    path = Path(key)
    if not path.is_file():
        raise InvalidInput(
            f"robot {key!r} is neither a bundled robot ({', '.join(registry.REGISTRY)}) nor a URDF file"
        )
    return path, path.stem, {}


def _check_leg_joints(leg_joints) -> tuple[str, ...]:
    """The 12 leg joint names as a tuple; anything else refused, naming what was given."""
    if (
        isinstance(leg_joints, str)
        or not isinstance(leg_joints, (list, tuple))
        or not all(isinstance(j, str) for j in leg_joints)
    ):
        raise InvalidInput(f"leg_joints must be a list of 12 distinct joint names, got {leg_joints!r}")
    if len(leg_joints) != 12 or len(set(leg_joints)) != 12:
        raise InvalidInput(f"leg_joints must be 12 distinct joint names, got {list(leg_joints)!r}")
    return tuple(leg_joints)


def _check_soles_object(soles) -> Mapping:
    """`soles` (given or the registry's) refused when missing or not an object keyed by foot."""
    if soles is None:
        raise InvalidInput(
            "soles must be given for a URDF: {'right': {'frame': …, 'x': (min, max), 'y': …}, 'left': …}"
        )
    if not isinstance(soles, Mapping):
        raise InvalidInput(f"soles must be an object {{'right': {{…}}, 'left': {{…}}}}, got {soles!r}")
    return soles


def _coefficients(
    defaults: dict, mu: float | None, motor_coefficient: float | None, collision_radius: float | None
) -> tuple[float, float, float]:
    """(friction coefficient mu, motor coefficient W/(N·m)², collision radius m), each given or the
    registry's default, checked finite and > 0."""
    mu = number(defaults.get("mu", 0.5) if mu is None else mu, "friction coefficient mu", positive=True)
    motor = number(
        defaults.get("motor_coefficient", 0.1) if motor_coefficient is None else motor_coefficient,
        "motor_coefficient",
        positive=True,
    )
    radius = number(
        defaults.get("collision_radius", 0.2) if collision_radius is None else collision_radius,
        "collision_radius (m)",
        positive=True,
    )
    return mu, motor, radius


def _check_override_joints(leg_joints: tuple[str, ...], dq_max, tau_max) -> None:
    """Per-joint `dq_max`/`tau_max` mappings may only name leg joints."""
    for key, value in (("dq_max", dq_max), ("tau_max", tau_max)):
        if isinstance(value, Mapping):
            unknown = sorted(set(value) - set(leg_joints))
            if unknown:
                raise InvalidInput(
                    f"{key} names {unknown[0]!r}, not a leg joint; expected some of {list(leg_joints)}"
                )


def _leg_model(
    path: Path, leg_joints: tuple[str, ...], fixed_joints: Mapping[str, float]
) -> tuple[pin.Model, dict]:
    """(floating-base Pinocchio model of the URDF reduced to the leg joints, {locked joint: angle (rad)})
    after checking the URDF's inertials, that the leg joints are revolute, and the reduced inertias."""
    _check_urdf_inertials(path)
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
            raise InvalidModel(
                f"leg joint {joint!r} is a {full.joints[j].shortname()}; only revolute "
                "joints with limits are supported"
            )
    lock_ids, q_lock, fixed = _locked_posture(full, set(leg_joints), fixed_joints)
    model = pin.buildReducedModel(full, lock_ids, q_lock)
    _check_inertias(model, path)
    return model, fixed


def load_robot(
    name_or_path: str | Path,
    *,
    leg_joints: list[str] | tuple[str, ...] | None = None,
    soles: Mapping[str, Mapping[str, object]] | None = None,
    fixed_joints: Mapping[str, float] | None = None,
    mu: float | None = None,
    dq_max: float | Mapping[str, float] | None = None,
    tau_max: float | Mapping[str, float] | None = None,
    motor_coefficient: float | None = None,
    collision_radius: float | None = None,
) -> Robot:
    """Load a bundled robot by name (`"hoap3"`), a robot description file (`*.json`, `safemotion.robot/1`:
    its URDF path relative to the file) or any humanoid URDF by path.

    For a URDF path, `leg_joints` (12 names: any order, it becomes the order of every q array) and
    `soles` ({"right"|"left": {"frame", "x": (min, max), "y": (min, max)}}, metres, sole frame) are
    required. Joints other than the legs are held at `fixed_joints` (rad; default 0 clipped into
    their limits). `dq_max`/`tau_max` override the URDF's speed (rad/s) and torque (N·m) limits.
    """
    given = {
        "leg_joints": leg_joints,
        "soles": soles,
        "mu": mu,
        "dq_max": dq_max,
        "tau_max": tau_max,
        "motor_coefficient": motor_coefficient,
        "collision_radius": collision_radius,
    }
    if str(name_or_path).endswith(".json") and str(name_or_path) not in registry.REGISTRY:
        if any(v is not None for v in given.values()) or fixed_joints is not None:
            raise InvalidInput(f"{str(name_or_path)!r} is a robot description: give its settings in the file")
        return robot_from_description(read_document(name_or_path, "robot"), Path(name_or_path).parent)
    path, name, defaults = _urdf_of(name_or_path)
    leg_joints = _check_leg_joints(leg_joints if leg_joints is not None else defaults.get("leg_joints", ()))
    soles = _check_soles_object(soles if soles is not None else defaults.get("soles"))
    _check_fixed_joints_object(fixed_joints)
    mu, motor, radius = _coefficients(defaults, mu, motor_coefficient, collision_radius)
    _check_override_joints(leg_joints, dq_max, tau_max)

    model, fixed = _leg_model(path, leg_joints, {**defaults.get("fixed_joints", {}), **(fixed_joints or {})})
    soles_checked = check_soles(model, soles, radius)
    add_sole_frames(model, soles_checked)
    limits = _limits(model, leg_joints, dq_max, tau_max)
    return Robot(
        name=name,
        urdf_path=str(path),
        leg_joints=leg_joints,
        limits=MappingProxyType(limits),
        soles=MappingProxyType(soles_checked),
        fixed_joints=MappingProxyType(fixed),
        mu=mu,
        motor_coefficient=motor,
        collision_radius=radius,
        pin_model=model,
        options=MappingProxyType({k: v for k, v in given.items() if v is not None}),
    )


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
                raise InvalidInput(
                    f"joint {joint!r} is a {full.joints[j].shortname()}; only 1-dof "
                    "joints can be set in fixed_joints"
                )
            continue
        idx = full.joints[j].idx_q
        lo, hi = full.lowerPositionLimit[idx], full.upperPositionLimit[idx]
        value = number(fixed_joints.get(joint, min(max(0.0, lo), hi)), f"fixed joint {joint!r} angle (rad)")
        if not lo <= value <= hi:
            raise InvalidInput(
                f"fixed joint {joint!r} angle {value!r} rad is outside its limits [{lo:g}, {hi:g}] rad"
            )
        q[idx] = value
        fixed[joint] = value
    return lock_ids, q, fixed


def _check_urdf_inertials(path: Path) -> None:
    """Each link's <inertial>, as written: <mass value> finite and ≥ 0, <inertia> six finite numbers (the URDF
    parser would otherwise drop a malformed one silently and plan with that link massless)."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError, ValueError) as exc:
        raise InvalidModel(f"cannot parse URDF {str(path)!r}: {exc}") from None
    for link in root.iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        where = f"URDF {str(path)!r}: link {link.get('name')!r}"
        mass = inertial.find("mass")
        values = {"mass": None if mass is None else mass.get("value")}
        inertia = inertial.find("inertia")
        for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
            values[key] = None if inertia is None else inertia.get(key)
        for key, text in values.items():
            try:
                v = float(text)
            except (TypeError, ValueError):
                v = math.nan
            if not math.isfinite(v) or (key == "mass" and v < 0):
                raise InvalidModel(
                    f"{where} <inertial> {key} is {text!r}; expected a finite number"
                    f"{' ≥ 0 (kg)' if key == 'mass' else ' (kg·m²)'}"
                )


def _check_inertias(model: pin.Model, path: Path) -> None:
    """Every body's mass finite and ≥ 0, its rotational inertia finite and positive semi-definite, and the
    robot's total mass > 0 (a URDF without <inertial> elements has none: its dynamics would be all zero)."""
    total = 0.0
    for j in range(1, model.njoints):
        body = model.inertias[j]
        mass, inertia = float(body.mass), np.asarray(body.inertia)
        where = f"URDF {str(path)!r}: the body moved by joint {model.names[j]!r}"
        if not (math.isfinite(mass) and mass >= 0):
            raise InvalidModel(f"{where} has mass {mass!r}; expected a finite mass ≥ 0 (kg)")
        if not np.all(np.isfinite(inertia)) or np.linalg.eigvalsh(inertia).min() < -1e-9 * max(
            1.0, abs(inertia).max()
        ):
            raise InvalidModel(
                f"{where} has a rotational inertia with eigenvalues "
                f"{np.round(np.linalg.eigvalsh(inertia), 6).tolist()}; expected a finite positive "
                "semi-definite matrix (kg·m²)"
            )
        total += mass
    if not total > 0:
        raise InvalidModel(
            f"URDF {str(path)!r}: total mass {total} kg; expected > 0 (give its links <inertial> "
            "elements with <mass> and <inertia>: the dynamics need them)"
        )


def _limits(model: pin.Model, leg_joints, dq_max, tau_max) -> dict:
    def override(value, joint, key):
        if value is None:
            return None
        if isinstance(value, Mapping):
            if joint not in value:
                return None  # the URDF's
            value = value[joint]
        return number(value, f"{key} for {joint!r}", positive=True)

    limits = {}
    for joint in leg_joints:
        j = model.getJointId(joint)
        iq, iv = model.joints[j].idx_q, model.joints[j].idx_v
        lim = {
            "q_min": float(model.lowerPositionLimit[iq]),
            "q_max": float(model.upperPositionLimit[iq]),
            "dq_max": override(dq_max, joint, "dq_max") or float(model.velocityLimit[iv]),
            "tau_max": override(tau_max, joint, "tau_max") or float(model.effortLimit[iv]),
        }
        for key, v in lim.items():
            if not math.isfinite(v) or (key in ("dq_max", "tau_max") and v <= 0):
                raise InvalidModel(
                    f"joint {joint!r} has no usable {key} ({v}); give it in the URDF or "
                    f"as load_robot({key}=…)"
                )
        if lim["q_min"] >= lim["q_max"]:
            raise InvalidModel(f"joint {joint!r} position limits [{lim['q_min']}, {lim['q_max']}] are empty")
        limits[joint] = MappingProxyType(lim)
    return limits
