"""The continuous constraints of docs/SPEC.md §3.8 as one SX vector g ≤ 0, with names, limits and scales.

Two-sided bounds are split in two. `scale` is the constraint's range, used to report margins in % and
to set the bisection tolerance: 2·limit for q (range), q̇ and Γ; m·g·(sole length or width) for the CoP
forms; m·g·μ' and m·g·μ'·(X+Y) for the cone's friction and yaw rows; (μ m g)² for the thesis's friction;
m·g for F_z; 0.1 m for the collision distance; 0.01 m for ground clearance.

Contact models (`CONTACT_MODELS`):
- "cone" (default): the contact wrench cone of the rectangular support sole (Caron, Pham, Nakamura,
  ICRA 2015): the 6-D ground wrench is a sum of four corner forces, each in the 4-sided friction pyramid
  |f_x|, |f_y| ≤ μ' f_z. μ' = μ·mu_scale/√2 inscribes the pyramid in the circular cone of coefficient μ,
  so the rows are conservative. Closed form, 16 rows linear in the wrench taken at the sole's centre:
  |f_x|, |f_y| ≤ μ' f_z, |τ_x| ≤ Y f_z, |τ_y| ≤ X f_z and τ_min ≤ τ_z ≤ τ_max with
  τ_min = −μ'(X+Y)f_z + |Y f_x − μ'τ_x| + |X f_y − μ'τ_y|,
  τ_max = μ'(X+Y)f_z − |Y f_x + μ'τ_x| − |X f_y + μ'τ_y|
  (X, Y: the sole's half-length and half-width, each reduced by the CoP inset). It covers CoP-in-sole,
  sliding and the yaw moment a flat sole can carry.
- "thesis": the thesis's rows — ZMP in the sole (four forms linear in F_z, M_x, M_y) and
  F_x² + F_y² ≤ μ² F_z², which ignores the yaw moment. Kept for the reproduction of Tables 4.1–4.4.

`Safety` shrinks limits for the tracking controller and the unmodelled: a fraction of each torque
(and speed) limit kept free, the CoP kept an inset away from the sole edges, a friction scale.

"floor" (required of every single-support motion by `verify`): the swing sole's four corners never below
z = −GROUND_TOLERANCE — the least a single-support model needs (a sole in the floor carries load the model
does not know of).

"ground" (a task constraint, not in the contact kinds): the four corners of the swing sole stay above the
floor, z ≥ SWING_CLEARANCE·w(τ) − GROUND_TOLERANCE·(1 − w(τ)), with w the swing window of the spline
basis (`SplineBasis.window`: 0 at both ends, 1 in the middle spans; for Ns = 5, w ≥ 0.67 on the middle
third of the motion). The tolerance exists only because a swing foot that starts and ends flat on the
floor has z = 0 at t = 0 and t = T (to the solver's precision), where no bound can prove z ≥ 0 strictly;
it fades out as the window opens, and mid-swing the corners must be a clearance above the floor, so the
optimiser can neither skim nor drag the foot (the old constant −0.5 mm let a kick drag its heel).
"""

from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass

import casadi as ca

from safemotion.errors import InvalidInput
from safemotion.model.quantities import SymbolicModel

THESIS_KINDS = ("q", "dq", "tau", "zmp", "friction", "fz", "collision")  # docs/SPEC.md §3.8, as in the thesis
CONE_KINDS = ("q", "dq", "tau", "cone", "fz", "collision")  # the full contact wrench cone
CONTACT_MODELS = {"cone": CONE_KINDS, "thesis": THESIS_KINDS}
KINDS = CONE_KINDS  # the default for every motion
TASK_KINDS = ("ground",)  # added by tasks that lift a foot off the floor
# double support (a model.double_support model): both feet's cones and the closed chain; the feet cannot
# collide (the chain holds them within CHAIN_POSITION_M of a collision-free posture)
TRANSFER_KINDS = ("q", "dq", "tau", "cone", "cone_arriving", "fz", "chain")
FLOOR_KINDS = (
    "floor",
)  # every single-support motion: the swing sole's corners never below z = −GROUND_TOLERANCE
ALL_KINDS = (
    ("q", "dq", "tau", "zmp", "friction", "cone", "fz", "collision")
    + TASK_KINDS
    + FLOOR_KINDS
    + ("cone_arriving", "chain")
)
CHAIN_POSITION_M = 5e-4  # the arriving sole's origin stays this close (Euclidean) to its target
CHAIN_ROTATION_RAD = 5e-3  # and its orientation within this angle of the target's
GROUND_TOLERANCE = 2e-5  # m, allowed below the floor where the swing window is closed (the rest ends)
SWING_CLEARANCE = 1e-3  # m, required above the floor where the swing window is open (mid-swing)
PYRAMID_FACES = 4
# cover of [0, T] accepted from a user (verify --intervals): measured 3.9 s / 0.4 GB at 1000,
# 38 s / 2.6 GB at 10 000
MAX_INTERVALS = 2_000


def contact_kinds(contact: str) -> tuple[str, ...]:
    """The continuous kinds of contact model `contact` ("cone" or "thesis")."""
    if contact not in CONTACT_MODELS:
        raise InvalidInput(f"contact model must be one of {sorted(CONTACT_MODELS)}, got {contact!r}")
    return CONTACT_MODELS[contact]


def contact_of(kinds) -> str:
    """The contact model a set of kinds uses."""
    return "cone" if "cone" in kinds else "thesis"


@dataclass(frozen=True)
class Safety:
    """Limits shrunk for robustness. `tau`, `dq`: fraction of each joint's torque / speed limit kept
    free (the certificate proves |Γ| ≤ (1 − tau)·Γ_max); `cop_m`: the centre of pressure kept this far (m)
    inside every sole edge; `mu_scale`: the friction coefficient used is mu_scale·μ."""

    tau: float = 0.0
    dq: float = 0.0
    cop_m: float = 0.0
    mu_scale: float = 1.0

    def __post_init__(self):
        for name in ("tau", "dq"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and 0 <= v < 1):
                raise InvalidInput(f"safety {name} headroom must be a fraction in [0, 1), got {v!r}")
        if not (math.isfinite(self.cop_m) and 0 <= self.cop_m < 0.05):
            raise InvalidInput(f"safety CoP inset must be in [0, 0.05) m, got {self.cop_m!r}")
        if not (math.isfinite(self.mu_scale) and 0 < self.mu_scale <= 1):
            raise InvalidInput(f"safety mu_scale must be in (0, 1], got {self.mu_scale!r}")

    def to_dict(self) -> dict:
        return asdict(self)

    def to_text(self) -> str:
        """The `parse` form, e.g. "tau=10%,cop=5mm" ("none" for the bare limits)."""
        parts = [f"{k}={v * 100:g}%" for k, v in (("tau", self.tau), ("dq", self.dq)) if v]
        parts += [f"cop={self.cop_m * 1000:g}mm"] if self.cop_m else []
        parts += [f"mu={self.mu_scale * 100:g}%"] if self.mu_scale != 1.0 else []
        return ",".join(parts) or "none"

    def at_least(self, other: "Safety") -> bool:
        """Every limit at least as shrunk as `other`'s (headrooms and inset ≥, friction scale ≤)."""
        return (
            self.tau >= other.tau
            and self.dq >= other.dq
            and self.cop_m >= other.cop_m
            and self.mu_scale <= other.mu_scale
        )

    @staticmethod
    def from_dict(d: dict | None) -> "Safety":
        d = d or {}
        if not isinstance(d, dict):
            raise InvalidInput(f"safety must be an object {{tau, dq, cop_m, mu_scale}}, got {d!r}")
        unknown = set(d) - {"tau", "dq", "cop_m", "mu_scale"}
        if unknown:
            raise InvalidInput(f"unknown safety fields {sorted(unknown)}; expected tau, dq, cop_m, mu_scale")
        for k, v in d.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise InvalidInput(f"safety {k} must be a number, got {v!r} ({type(v).__name__})")
        return Safety(**{k: float(v) for k, v in d.items()})

    @staticmethod
    def parse(text: str) -> "Safety":
        """From e.g. "tau=10%,dq=5%,cop=5mm,mu=90%" (percent or fractions; the inset in mm or m)."""
        values: dict = {}
        if text.strip().lower() == "none":
            return Safety()
        for part in filter(None, (p.strip() for p in text.split(","))):
            m = re.fullmatch(r"(tau|dq|cop|zmp|mu)\s*=\s*([0-9.eE+-]+)\s*(%|mm|m)?", part)
            if not m:
                raise InvalidInput(
                    f"bad safety margin {part!r}; expected e.g. tau=10%, dq=5%, cop=5mm, mu=90%"
                )
            key, number, unit = m.group(1), float(m.group(2)), m.group(3)
            if key in ("cop", "zmp"):
                values["cop_m"] = number / 1000 if unit == "mm" else number
            else:
                v = number / 100 if unit == "%" else number
                values["mu_scale" if key == "mu" else key] = v
        return Safety(**values)


DEFAULT_SAFETY = Safety(tau=0.10, cop_m=0.005)


@dataclass(frozen=True)
class ConstraintInfo:
    name: str  # e.g. "tau_max[r_knee]", "zmp_x_max"
    kind: str  # one of ALL_KINDS
    scale: float  # range of the constraint, in g's units


def sole_corners(robot, foot: str) -> dict[str, tuple[float, float]]:
    """The four corners (m, sole frame) of `foot`'s sole rectangle, by name."""
    (x0, x1), (y0, y1) = robot.soles[foot]["x"], robot.soles[foot]["y"]
    return {"toe_left": (x1, y1), "toe_right": (x1, y0), "heel_left": (x0, y1), "heel_right": (x0, y0)}


def corner_height(values: dict, cx: float, cy: float):
    """Height (m) above the floor of the point (cx, cy, 0) of the swing sole frame."""
    r = values["swing_rotation"]  # row-major support←swing rotation
    return values["swing_position"][2] + r[6] * cx + r[7] * cy


def cone_rows(wrench, sole: dict, mu: float, inset: float = 0.0) -> list[tuple[object, str, float]]:
    """The 16 contact-wrench-cone rows (expr ≤ 0, name, scale per unit F_z) of a rectangular sole.

    `wrench` = (F, M) of the ground on the foot at the sole frame's origin, in the sole frame; `sole` =
    {"x": (min, max), "y": (min, max)} (m); `mu` the circular-cone coefficient (the pyramid inscribed in
    it is used). Works on SX and on NumPy arrays (last axis of length 6)."""
    (x0, x1), (y0, y1) = sole["x"], sole["y"]
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    half_x, half_y = (x1 - x0) / 2 - inset, (y1 - y0) / 2 - inset
    if half_x <= 0 or half_y <= 0:
        raise InvalidInput(
            f"CoP inset {inset} m leaves no sole (half sizes {half_x + inset}, {half_y + inset} m)"
        )
    m = mu / math.sqrt(2)
    fx, fy, fz, mx, my, mz = (wrench[..., i] if hasattr(wrench, "ndim") else wrench[i] for i in range(6))
    tx, ty, tz = mx - cy * fz, my + cx * fz, mz - cx * fy + cy * fx  # moment about the sole centre
    xy = half_x + half_y
    rows = [
        (fx - m * fz, "cone_fx_max", m),
        (-fx - m * fz, "cone_fx_min", m),
        (fy - m * fz, "cone_fy_max", m),
        (-fy - m * fz, "cone_fy_min", m),
        (tx - half_y * fz, "cone_cop_y_max", 2 * half_y),
        (-tx - half_y * fz, "cone_cop_y_min", 2 * half_y),
        (-ty - half_x * fz, "cone_cop_x_max", 2 * half_x),
        (ty - half_x * fz, "cone_cop_x_min", 2 * half_x),
    ]
    for s1 in (1, -1):
        for s2 in (1, -1):
            tag = f"{'+' if s1 > 0 else '-'}{'+' if s2 > 0 else '-'}"
            rows.append(
                (
                    tz - m * xy * fz + s1 * (half_y * fx + m * tx) + s2 * (half_x * fy + m * ty),
                    f"cone_yaw_max[{tag}]",
                    m * xy,
                )
            )
            rows.append(
                (
                    -tz - m * xy * fz + s1 * (half_y * fx - m * tx) + s2 * (half_x * fy - m * ty),
                    f"cone_yaw_min[{tag}]",
                    m * xy,
                )
            )
    return rows


Row = tuple[object, str, str, float]  # (expression ≤ 0, name, kind, scale in the expression's units)


def constraint_expressions(
    model: SymbolicModel, values: dict[str, ca.SX], kinds=KINDS, safety: Safety = Safety()
) -> tuple[ca.SX, list[ConstraintInfo]]:
    """(g, infos): g stacked so that every entry must be ≤ 0, built from model quantities `values`,
    against the limits shrunk by `safety`."""
    robot = model.robot
    weight = robot.mass * float(abs(model.tree.gravity[2]))
    rows = joint_rows(robot, values, kinds, safety) + support_rows(model, values, kinds, safety, weight)
    if "collision" in kinds:
        rows.append((-values["collision_distance"], "self_collision", "collision", 0.1))
    if "cone_arriving" in kinds:  # the arriving foot's wrench per unit load, its sole frame
        rows += [
            (expr, name.replace("cone_", "cone_arriving_"), "cone_arriving", weight * unit)
            for expr, name, unit in cone_rows(
                values["unit_arriving"], robot.soles[model.swing], safety.mu_scale * robot.mu, safety.cop_m
            )
        ]
    if "chain" in kinds:
        rows += chain_rows(values)
    rows += swing_sole_rows(robot, model.swing, values, kinds)
    return ca.vertcat(*(r[0] for r in rows)), [
        ConstraintInfo(name, kind, float(scale)) for _, name, kind, scale in rows
    ]


def joint_rows(robot, values: dict[str, ca.SX], kinds, safety: Safety) -> list[Row]:
    """Per leg joint, its position (rad), speed (rad/s) and torque (N·m) limits, both sides; speed and
    torque limits shrunk by the safety headroom."""
    rows = []
    for i, joint in enumerate(robot.leg_joints):
        lim = robot.limits[joint]
        if "q" in kinds:
            span = lim["q_max"] - lim["q_min"]
            rows.append((values["q"][i] - lim["q_max"], f"q_max[{joint}]", "q", span))
            rows.append((lim["q_min"] - values["q"][i], f"q_min[{joint}]", "q", span))
        if "dq" in kinds:
            dq_lim = (1 - safety.dq) * lim["dq_max"]
            rows.append((values["dq"][i] - dq_lim, f"dq_max[{joint}]", "dq", 2 * lim["dq_max"]))
            rows.append((-dq_lim - values["dq"][i], f"dq_min[{joint}]", "dq", 2 * lim["dq_max"]))
        if "tau" in kinds:
            tau_lim = (1 - safety.tau) * lim["tau_max"]
            rows.append((values["tau"][i] - tau_lim, f"tau_max[{joint}]", "tau", 2 * lim["tau_max"]))
            rows.append((-tau_lim - values["tau"][i], f"tau_min[{joint}]", "tau", 2 * lim["tau_max"]))
    return rows


def support_rows(
    model: SymbolicModel, values: dict[str, ca.SX], kinds, safety: Safety, weight: float
) -> list[Row]:
    """The support sole's contact rows from the ground wrench (N, N·m; support sole frame): the thesis's
    ZMP and friction, the contact wrench cone, F_z ≥ 0 (module docstring); `weight` m·g (N) scales them."""
    robot, w, rows = model.robot, values["wrench"], []
    fz, mx, my = w[2], w[3], w[4]
    sole = robot.soles[model.support]
    (x0, x1), (y0, y1) = sole["x"], sole["y"]
    if "zmp" in kinds:
        d = safety.cop_m
        rows += [
            (-my - (x1 - d) * fz, "zmp_x_max", "zmp", weight * (x1 - x0)),
            (my + (x0 + d) * fz, "zmp_x_min", "zmp", weight * (x1 - x0)),
            (mx - (y1 - d) * fz, "zmp_y_max", "zmp", weight * (y1 - y0)),
            ((y0 + d) * fz - mx, "zmp_y_min", "zmp", weight * (y1 - y0)),
        ]
    if "friction" in kinds:
        mu = safety.mu_scale * robot.mu
        rows.append((w[0] ** 2 + w[1] ** 2 - mu**2 * fz**2, "friction", "friction", (robot.mu * weight) ** 2))
    if "cone" in kinds:
        rows += [
            (expr, name, "cone", weight * unit)
            for expr, name, unit in cone_rows(w, sole, safety.mu_scale * robot.mu, safety.cop_m)
        ]
    if "fz" in kinds:
        rows.append((-fz, "fz_min", "fz", weight))
    return rows


def chain_rows(values: dict[str, ca.SX]) -> list[Row]:
    """The closed chain of double support: the arriving sole's origin within CHAIN_POSITION_M (m) of its
    target and its orientation within CHAIN_ROTATION_RAD of the target's (`constants`: position, then the
    row-major rotation; support sole frame)."""
    target = values["constants"]
    dp = values["swing_position"] - target[:3]
    position = (ca.dot(dp, dp) - CHAIN_POSITION_M**2, "chain_position", "chain", CHAIN_POSITION_M**2)
    e = ca.mtimes(ca.reshape(target[3:12], 3, 3), ca.reshape(values["swing_rotation"], 3, 3).T)  # R*ᵀ R
    vee = ca.vertcat(e[2, 1] - e[1, 2], e[0, 2] - e[2, 0], e[1, 0] - e[0, 1]) / 2  # sin θ · axis
    return [
        position,
        (
            ca.dot(vee, vee) - math.sin(CHAIN_ROTATION_RAD) ** 2,
            "chain_rotation",
            "chain",
            math.sin(CHAIN_ROTATION_RAD) ** 2,
        ),
    ]


def swing_sole_rows(robot, swing: str, values: dict[str, ca.SX], kinds) -> list[Row]:
    """The swing sole's corners above the floor (m): "floor" never below −GROUND_TOLERANCE, "ground" above
    the clearance the swing window asks for (module docstring)."""
    rows = []
    if "floor" in kinds:  # implied by "ground" (whose allowance is never below −GROUND_TOLERANCE)
        for name, (cx, cy) in sole_corners(robot, swing).items():
            rows.append((-GROUND_TOLERANCE - corner_height(values, cx, cy), f"floor[{name}]", "floor", 0.01))
    if "ground" in kinds:
        for name, (cx, cy) in sole_corners(robot, swing).items():
            w = values["window"]
            allowed = SWING_CLEARANCE * w - GROUND_TOLERANCE * (1 - w)
            rows.append((allowed - corner_height(values, cx, cy), f"ground[{name}]", "ground", 0.01))
    return rows
