"""A walk from any planner (`safemotion.plan/1`): the robot, a contact schedule and the joint trajectories of
each phase as portable splines — read and checked here, certified by `certify.walk`.

Document (docs/DESIGN.md §4.1): `robot` (a bundled name or a description), optional `fixed_joints`,
`joints` (the names every phase's `splines` list follows; a phase may key its splines by name instead),
`phases`: per phase `t0`, `t1` (s, walk time; consecutive phases meet: no overlap, no gap, to
`TIME_TOLERANCE_S`), `contacts` (one or two soles — the robot's foot names or their sole frames — each
`{"x", "y", "yaw"}`: the sole flat on the floor z = 0 at that world pose), `splines` (per joint
`{"knots", "coefficients", "degree"}` over the phase's own time [0, t1 − t0], the arguments of
`scipy.interpolate.BSpline`), optional `join` (how many derivatives of q continue from the previous phase:
2 — q, q̇, q̈ — by default, 1, 0, or −1 for none), optional in double support `load` (the planner's own
split: {"sole", "knots", "coefficients", "degree"}, the B-spline of that sole's share K ∈ [0, 1] of the
normal load over the phase's time — the split the verifier tries first); optional `safety` ({"tau", "dq",
"cop_m", "mu_scale"}, `certify.constraints.Safety`: the margins the walk claims, what `verify` checks by
default; none: the bare limits) and `source` (free form). The floating base is implied by the stance foot: a
single-support phase is a motion on its stance sole; a double-support phase is rooted at one sole (the
previous phase's stance foot when there is one), the other held at its scheduled pose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from safemotion.errors import InvalidInput
from safemotion.io import check_kind, read_document
from safemotion.robot.load import Robot, robot_from_description
from safemotion.trajectory.spline import JointSpline, SplineMotion

TIME_TOLERANCE_S = 1e-9  # phases meet to this, and a phase's splines end at t1 − t0 to this
POSE_FIELDS = ("x", "y", "yaw")


def pose_matrix(x: float, y: float, yaw: float) -> np.ndarray:
    """4×4 world ← sole of a sole flat on the floor at (x, y) turned by yaw (rad)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0, x], [s, c, 0, y], [0, 0, 1, 0], [0, 0, 0, 1.0]])


@dataclass(frozen=True)
class Phase:
    """One phase of the schedule: its time span (walk time, s), the soles in contact (foot → (x, y, yaw)),
    its splines as a motion on its root sole, and the derivatives of q continuing from the previous phase."""

    index: int
    t0: float
    t1: float
    contacts: dict
    motion: SplineMotion
    join: int
    load: tuple[str, JointSpline] | None = None  # double support: the planner's share of one sole

    @property
    def kind(self) -> str:
        return "single" if len(self.contacts) == 1 else "double"

    @property
    def root(self) -> str:
        return self.motion.support

    def pose(self, foot: str) -> np.ndarray:
        return pose_matrix(*self.contacts[foot])


@dataclass(frozen=True)
class WalkPlan:
    robot: Robot
    phases: tuple[Phase, ...]
    data: dict


def _number(value, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InvalidInput(f"{what} must be a finite number, got {value!r:.80}")
    return float(value)


def _foot(robot: Robot, name, where: str) -> str:
    """The robot's foot named `name` (a foot name or its sole frame), else InvalidInput."""
    frames = {robot.soles[f]["frame"]: f for f in robot.soles}
    if name in robot.soles:
        return name
    if name in frames:
        return frames[name]
    raise InvalidInput(
        f"{where} names sole {name!r}, not a sole of robot {robot.name!r} (expected one of "
        f"{', '.join(sorted(robot.soles))} or their frames {', '.join(sorted(frames))})"
    )


def _contacts(robot: Robot, raw, where: str) -> dict:
    if not isinstance(raw, dict) or not 1 <= len(raw) <= 2:
        raise InvalidInput(
            f"{where}: 'contacts' must be an object of one or two soles in contact, each "
            f'{{"x", "y", "yaw"}} (a phase with no contact, a flight, is not supported), got {raw!r:.120}'
        )
    out = {}
    for name, pose in raw.items():
        foot = _foot(robot, name, where)
        if foot in out:
            raise InvalidInput(f"{where} names sole {foot!r} twice")
        if not isinstance(pose, dict) or set(pose) != set(POSE_FIELDS):
            raise InvalidInput(
                f'{where}: the pose of sole {name!r} must be {{"x", "y", "yaw"}}, got {pose!r:.80}'
            )
        out[foot] = tuple(_number(pose[k], f"{where}: sole {name!r} {k}") for k in POSE_FIELDS)
    return out


def _root(contacts: dict, previous: dict | None, following: dict | None) -> str:
    """The sole a phase's model is rooted at (module docstring)."""
    if len(contacts) == 1:
        return next(iter(contacts))
    if previous is not None and len(previous) == 1 and next(iter(previous)) in contacts:
        return next(iter(previous))
    if following is not None and len(following) == 1:
        return "left" if next(iter(following)) == "right" else "right"
    return "right" if "right" in contacts else sorted(contacts)[0]


def _motion(d: dict, raw: dict, robot: Robot, root: str, where: str, t0: float, t1: float) -> SplineMotion:
    fields = {"support": root, "robot": None, "splines": raw.get("splines")}
    if isinstance(raw.get("splines"), list):
        names = d.get("joints")
        if not isinstance(names, list) or not all(isinstance(j, str) for j in names):
            raise InvalidInput(
                f"{where}: its splines are a list, so the walk document's 'joints' must list the joint names "
                f"they follow (or key the phase's splines by joint name), got {names!r:.80}"
            )
        fields["joints"] = names
    try:
        motion = SplineMotion.from_dict(fields).for_robot(robot)
    except InvalidInput as exc:
        raise InvalidInput(f"{where}: {exc}") from None
    if abs(motion.duration - (t1 - t0)) > TIME_TOLERANCE_S:
        raise InvalidInput(
            f"{where}: its splines end at {motion.duration!r} s of phase time, the schedule gives "
            f"t1 − t0 = {t1 - t0!r} s"
        )
    return motion


def _span(raw: dict, where: str, previous_end: float | None, index: int) -> tuple[float, float]:
    t0, t1 = (_number(raw.get(k), f"{where}: {k}") for k in ("t0", "t1"))
    if not t1 > t0:
        raise InvalidInput(f"{where}: t1 = {t1!r} s must be after t0 = {t0!r} s")
    if previous_end is not None and t0 < previous_end - TIME_TOLERANCE_S:
        raise InvalidInput(
            f"{where} overlaps phase {index - 1}: it starts at t0 = {t0!r} s, before phase {index - 1} "
            f"ends (t1 = {previous_end!r} s); expected consecutive phases to meet"
        )
    if previous_end is not None and t0 > previous_end + TIME_TOLERANCE_S:
        raise InvalidInput(
            f"{where} leaves a gap after phase {index - 1}: it starts at t0 = {t0!r} s, phase {index - 1} "
            f"ends at t1 = {previous_end!r} s; expected consecutive phases to meet"
        )
    return t0, t1


def _join(raw: dict, where: str) -> int:
    join = raw.get("join", 2)
    if join not in (-1, 0, 1, 2) or isinstance(join, bool):
        raise InvalidInput(f"{where}: join must be 2, 1, 0 or -1 (derivatives of q continuous), got {join!r}")
    return int(join)


def _load(robot: Robot, raw: dict, where: str, contacts: dict, motion: SplineMotion):
    """A double-support phase's `load` (module docstring) as (foot, spline), or None."""
    if "load" not in raw:
        return None
    load = raw["load"]
    if len(contacts) != 2 or not isinstance(load, dict):
        raise InvalidInput(
            f'{where}: \'load\' is a double-support phase\'s split, {{"sole", "knots", "coefficients", '
            f'"degree"}}; got {load!r:.80} in a phase with {len(contacts)} sole(s) in contact'
        )
    foot = _foot(robot, load.get("sole"), f"{where}: its load")
    spline = JointSpline.parse(f"{where} load", load)
    start, end = spline.domain
    if abs(start) > TIME_TOLERANCE_S or abs(end - motion.duration) > TIME_TOLERANCE_S:
        raise InvalidInput(
            f"{where}: its load spline covers [{start!r}, {end!r}] s of phase time, expected "
            f"[0, {motion.duration!r}]"
        )
    return foot, spline


def plan_robot(d: dict, path: str | Path | None, robot_file: str | None = None) -> Robot:
    """The robot the document names (or the description file `robot_file`), its held joints as given."""
    fixed = d.get("fixed_joints") or None
    if robot_file:
        return robot_from_description(read_document(robot_file, "robot"), Path(robot_file).parent, fixed)
    if d.get("robot") is None:
        raise InvalidInput("the walk document names no robot: give it a 'robot' field or --robot robot.json")
    return robot_from_description(d["robot"], Path(path).parent if path else Path("."), fixed)


def parse_plan(d: dict, path: str | Path | None = None, robot_file: str | None = None) -> WalkPlan:
    """The checked walk of document `d` (module docstring); every error names the phase and the value."""
    check_kind(d, "plan", str(path or "walk document"))
    robot = plan_robot(d, path, robot_file)
    raw_phases = d.get("phases")
    if not isinstance(raw_phases, list) or not raw_phases:
        raise InvalidInput("the walk document needs 'phases': a non-empty list of phases")
    for i, raw in enumerate(raw_phases):
        if not isinstance(raw, dict):
            raise InvalidInput(f"phase {i} must be an object, got {raw!r:.80}")
    contacts = [_contacts(robot, raw.get("contacts"), f"phase {i}") for i, raw in enumerate(raw_phases)]
    phases, end = [], None
    for i, raw in enumerate(raw_phases):
        where = f"phase {i}"
        t0, t1 = _span(raw, where, end, i)
        root = _root(
            contacts[i], contacts[i - 1] if i else None, contacts[i + 1] if i + 1 < len(contacts) else None
        )
        motion = _motion(d, raw, robot, root, where, t0, t1)
        load = _load(robot, raw, where, contacts[i], motion)
        phases.append(Phase(i, t0, t1, contacts[i], motion, _join(raw, where) if i else -1, load))
        end = t1
    return WalkPlan(robot, tuple(phases), d)


def read_plan(path: str | Path, robot_file: str | None = None) -> WalkPlan:
    return parse_plan(read_document(path, "plan"), path, robot_file)
