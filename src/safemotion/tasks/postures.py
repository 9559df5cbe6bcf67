"""Postures and the step graph of SPEC §6 (thesis §6.2, Table 6.1).

A posture places the swing foot in the support foot's sole frame by (L, l, α): L forward (x), α the
yaw, turned outwards (to the right for the right foot), and l — our convention — the *gap between the two
soles*: the smallest distance between the sole rectangles on the floor (2 cm). The thesis measures l
"between the feet frames", but on HOAP-3 the frames are 7.8 cm apart at the zero posture, so 2 cm between
frames would put the soles through each other; the gap is what keeps the feet apart and collision-free.

Each posture is solved (IK) as two full static configurations, both soles flat on the floor at the
posture's placement, the pelvis upright at PELVIS_HEIGHT_M with its yaw halfway between the feet's:
"support" — the CoM over the support sole's centre moved COM_SHIFT_M towards the other foot's — and
"placed" — the same over the placed sole (the centres themselves are out of HOAP-3's reach for the turned
postures). A step A → B (`Step`) is the swing from A "placed" to B "support" (the foot A stands on — B's
support — carries the robot; the other foot moves from where A leaves it to B), then the double-support
transfer from B "support" to B "placed". So the end of every step is exactly the start of the next.

Names: posture k ∈ 1…4 of Table 6.1 on support foot "L" or "R" is "L1" … "R4" ("L1": the right foot 5 cm
ahead of the left); a step is "A-B", e.g. "R1-L1" (the thesis's straight step of the right foot).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.optimize import least_squares

from safemotion.errors import InvalidInput
from safemotion.model.quantities import build_model
from safemotion.model.rnea import rnea
from safemotion.robot.load import Robot

# Table 6.1: number → (L (m), l (m), α (rad), what the thesis calls it)
TABLE_6_1 = {1: (0.05, 0.02, 0.0, "foot forward"), 2: (0.05, 0.02, math.radians(30), "foot forward, turned out"),
             3: (0.0, 0.02, math.radians(30), "foot beside, turned out"), 4: (0.0, 0.02, 0.0, "foot beside")}
PELVIS_HEIGHT_M = 0.28  # m above the floor (HOAP-3 at the zero posture: 0.305 m; knees bent 0.3–0.8 rad)
PELVIS_YAW = {"support": 0.5, "placed": 0.5}  # pelvis yaw, fraction of the placed foot's yaw
COM_SHIFT_M = 0.015  # the CoM over the loaded sole's centre moved this far towards the other foot's
IK_TOLERANCE = 1e-11  # residual (m, rad) of a solved posture
JOINT_ROOM = 0.02  # rad, every joint of a posture at least this far inside its limits


@dataclass(frozen=True)
class Posture:
    name: str  # e.g. "L1"
    number: int  # row of Table 6.1
    support: str  # "left" or "right"
    length_m: float
    gap_m: float
    yaw_rad: float  # outward turn (≥ 0)

    @property
    def placed(self) -> str:
        return "left" if self.support == "right" else "right"

    @property
    def turned(self) -> bool:
        return self.yaw_rad != 0.0


@dataclass(frozen=True)
class Step:
    name: str  # "A-B"
    start: Posture  # A: the swing starts in A, loaded on A's placed foot
    end: Posture  # B: the swing ends in B (loaded on B's support), the transfer loads B's placed foot

    @property
    def support(self) -> str:
        """The foot that carries the robot during the swing (the transfer's departing foot)."""
        return self.end.support

    @property
    def swing(self) -> str:
        return self.end.placed


def postures() -> dict[str, Posture]:
    """The 8 postures: Table 6.1 on the left support foot, and their mirror images on the right."""
    out = {}
    for support, tag in (("left", "L"), ("right", "R")):
        for k, (length, gap, yaw, _) in TABLE_6_1.items():
            out[f"{tag}{k}"] = Posture(f"{tag}{k}", k, support, length, gap, yaw)
    return out


def posture(name: str) -> Posture:
    table = postures()
    if name not in table:
        raise InvalidInput(f"unknown posture {name!r}; expected one of {sorted(table)}")
    return table[name]


def rule_violations(a: Posture, b: Posture) -> list[str]:
    """Why the step a → b is not in the graph (SPEC §6): empty when it is.
    1. the support foot changes every step: b's support is the other foot than a's;
    2. no two turns in a row in opposite directions: a turned and b turned (with supports alternating, a
       turn out of a's foot then out of b's foot is a turn one way then the other — "duck walking");
    3. no two support changes in a row: a step changes the support exactly once (its transfer), so no
       step may start and end on the same support foot — with rule 1's reading this removes nothing more."""
    out = []
    if a.support == b.support:
        out += ["the support foot must change every step", "two support changes in a row"]
    if a.turned and b.turned:
        out.append("two turns in a row in opposite directions")
    return out


def step_graph() -> dict[str, Step]:
    """The steps allowed by `rule_violations` among the 8 postures (24: 12 and their mirror images)."""
    table = postures()
    return {f"{a}-{b}": Step(f"{a}-{b}", table[a], table[b]) for a in table for b in table
            if not rule_violations(table[a], table[b])}


def step(name: str) -> Step:
    graph = step_graph()
    if name not in graph:
        raise InvalidInput(f"unknown step {name!r}; expected one of {sorted(graph)}")
    return graph[name]


def _sole_polygon(robot: Robot, foot: str, x: float = 0.0, y: float = 0.0, yaw: float = 0.0) -> np.ndarray:
    (x0, x1), (y0, y1) = robot.soles[foot]["x"], robot.soles[foot]["y"]
    c, s = math.cos(yaw), math.sin(yaw)
    pts = np.array([(x0, y0), (x1, y0), (x1, y1), (x0, y1)])
    return pts @ np.array([[c, s], [-s, c]]) + [x, y]


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    t = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + t * (b - a))))


def sole_gap(robot: Robot, support: str, pose: tuple[float, float, float]) -> float:
    """Smallest distance (m) between the support sole and the other sole at (x, y, yaw) in its frame
    (0 when they overlap: then some edge of one crosses the other or a corner lies inside)."""
    other = "left" if support == "right" else "right"
    p, q = _sole_polygon(robot, support), _sole_polygon(robot, other, *pose)

    def inside(pt, poly):
        edges = [(poly[(i + 1) % 4] - poly[i], pt - poly[i]) for i in range(4)]
        signs = [e[0] * d[1] - e[1] * d[0] for e, d in edges]
        return all(s >= 0 for s in signs) or all(s <= 0 for s in signs)
    if any(inside(v, q) for v in p) or any(inside(v, p) for v in q):
        return 0.0
    return min(min(_segment_distance(v, a[i], a[(i + 1) % 4]) for v in b for i in range(4))
               for a, b in ((p, q), (q, p)))


def placement(robot: Robot, p: Posture) -> tuple[float, float, float]:
    """(x, y, yaw) of the placed foot's sole frame in the support sole frame: x = L, the yaw outwards, y
    such that the gap between the soles is l (bisection on the lateral offset)."""
    return _cached(("placement", _robot_key(robot), p), lambda: _placement(robot, p))


def _placement(robot: Robot, p: Posture) -> tuple[float, float, float]:
    side = -1.0 if p.support == "left" else 1.0  # the right foot lies at −y of the left one
    yaw = side * p.yaw_rad  # outwards: the right foot turns right (−), the left foot left (+)
    lo, hi = 0.0, 0.5
    for _ in range(80):
        mid = (lo + hi) / 2
        if sole_gap(robot, p.support, (p.length_m, side * mid, yaw)) < p.gap_m:
            lo = mid
        else:
            hi = mid
    return p.length_m, side * hi, yaw


def _rot_z(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def sole_centre(robot: Robot, foot: str) -> np.ndarray:
    (x0, x1), (y0, y1) = robot.soles[foot]["x"], robot.soles[foot]["y"]
    return np.array([(x0 + x1) / 2, (y0 + y1) / 2])


_CACHE: dict = {}


def _cached(key, make):
    if key not in _CACHE:
        _CACHE[key] = make()
    return _CACHE[key]


def _robot_key(robot: Robot) -> tuple:
    return repr(robot.description), tuple(sorted(robot.fixed_joints.items()))


def _ik_function(robot: Robot, support: str) -> ca.Function:
    """q → (placed sole position, rotation row-major, CoM, pelvis position, rotation row-major) rooted at
    the `support` sole."""
    model = build_model(robot, support)
    tree = model.tree
    q = model.q
    zero = ca.SX.zeros(len(robot.leg_joints))
    res = rnea(tree, q, zero, zero)
    pelvis = [b.name for b in tree.bodies].index(robot.pin_model.names[1])  # the free base (URDF root link)
    values = dict(zip(model.names, model.pointwise(q, zero, zero)))
    w = res.world[pelvis]
    return ca.Function("posture_ik", [q], [values["swing_position"], values["swing_rotation"], values["com"],
                                           w.p, ca.reshape(w.R.T, 9, 1)])


def configuration(robot: Robot, name: str, loaded: str) -> np.ndarray:
    """Joint angles (rad, leg_joints order) of posture `name` with the CoM over the sole centre of its
    "support" foot or of its "placed" foot (module docstring). Raises `InvalidInput` if IK fails."""
    return _cached(("q", _robot_key(robot), name, loaded), lambda: _solve(robot, name, loaded)).copy()


def transfer_path(robot: Robot, name: str, fractions) -> np.ndarray:
    """(len(fractions), 12) static configurations of posture `name` with the CoM moved the given fractions
    of the way from its "support" target to its "placed" one (the pelvis yaw likewise): a closed-chain
    path the transfer's first guess is fitted to."""
    return np.array([_solve(robot, name, "support", float(f)) for f in fractions])


def _solve(robot: Robot, name: str, loaded: str, fraction: float | None = None) -> np.ndarray:
    if loaded not in ("support", "placed"):
        raise InvalidInput(f"loaded must be 'support' or 'placed', got {loaded!r}")
    p = posture(name)
    x, y, yaw = placement(robot, p)
    target_r = _rot_z(yaw)
    centres = {"support": sole_centre(robot, p.support),
               "placed": np.array([x, y]) + target_r[:2, :2] @ sole_centre(robot, p.placed)}
    other = centres["placed" if loaded == "support" else "support"]
    toward = (other - centres[loaded]) / np.linalg.norm(other - centres[loaded])
    com_target = centres[loaded] + COM_SHIFT_M * toward
    pelvis_r = _rot_z(PELVIS_YAW[loaded] * yaw)
    if fraction is not None:  # part of the way from the "support" configuration to the "placed" one
        placed_target = centres["placed"] + COM_SHIFT_M * (centres["support"] - centres["placed"]) / \
            np.linalg.norm(centres["support"] - centres["placed"])
        com_target = (1 - fraction) * com_target + fraction * placed_target
        pelvis_r = _rot_z(((1 - fraction) * PELVIS_YAW["support"] + fraction * PELVIS_YAW["placed"]) * yaw)
    f = _cached(("ik", _robot_key(robot), p.support), lambda: _ik_function(robot, p.support))
    n = len(robot.leg_joints)

    def residual(q):
        pos, rot, com, pp, pr = (np.asarray(v).ravel() for v in f(q))
        return np.concatenate([pos - [x, y, 0.0], rot - target_r.ravel(), com[:2] - com_target,
                               [pp[2] - PELVIS_HEIGHT_M], pr - pelvis_r.ravel()])

    q_sym = ca.SX.sym("q", n)
    out = ca.vertcat(*f(q_sym))
    jf = ca.Function("posture_ik_jacobian", [q_sym], [ca.jacobian(out, q_sym)])
    sel = np.r_[0:3, 3:12, 12:14, 17, 18:27]

    def jacobian(q):
        return np.asarray(jf(q))[sel]

    lo, hi = robot.limit_array("q_min"), robot.limit_array("q_max")
    guess = np.zeros(n)
    idx = {j: i for i, j in enumerate(robot.leg_joints)}
    for side in ("r", "l"):
        guess[idx[f"{side}_hip_pitch"]], guess[idx[f"{side}_knee"]] = -0.25, 0.5
        guess[idx[f"{side}_ankle_pitch"]] = -0.25
    sol = least_squares(residual, np.clip(guess, lo + 1e-3, hi - 1e-3), jac=jacobian, bounds=(lo, hi),
                        xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=2000)
    q = sol.x
    err = np.abs(residual(q)).max()
    if not np.isfinite(err) or err > IK_TOLERANCE:
        raise InvalidInput(f"posture {name} ({loaded}) is unreachable by {robot.name}: IK residual {err:.2e} "
                           f"(m, rad) at pelvis height {PELVIS_HEIGHT_M} m")
    if np.any(q < lo + JOINT_ROOM) or np.any(q > hi - JOINT_ROOM):
        bad = [robot.leg_joints[i] for i in np.flatnonzero((q < lo + JOINT_ROOM) | (q > hi - JOINT_ROOM))]
        raise InvalidInput(f"posture {name} ({loaded}) needs joints {bad} within {JOINT_ROOM} rad of their limits")
    return q


def placement_pose(robot: Robot, name: str) -> np.ndarray:
    """(12,) the placed sole's position (m) then rotation row-major in the support sole frame — the
    double-support chain target of the transfer that ends a step in posture `name`."""
    x, y, yaw = placement(robot, posture(name))
    return np.r_[x, y, 0.0, _rot_z(yaw).ravel()]
