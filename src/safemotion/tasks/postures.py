"""Postures and the step graph of docs/SPEC.md §6.2 (thesis §6.2, Table 6.1).

A posture places the swing foot in the support foot's sole frame by (L, l, α): L forward (x), α the
yaw, turned outwards (to the right for the right foot), and l — our convention — the *gap between the two
soles*: the smallest distance between the sole rectangles on the floor (2 cm). The thesis measures l
"between the feet frames", but on HOAP-3 the frames are 7.8 cm apart at the zero posture, so 2 cm between
frames would put the soles through each other; the gap is what keeps the feet apart and collision-free.

Each posture is solved as two full static configurations (`stance`), both soles flat on the floor at the
posture's placement, the pelvis upright with its yaw halfway between the feet's: "support" — the robot
loaded on the support foot, its CoM above that sole — and "placed" — loaded on the placed foot. Of all
such configurations, the one with the most torque headroom: the CoM (at least COM_MARGIN_M inside every
edge of the loaded sole) and the pelvis height (within PELVIS_HEIGHT_RANGE_M) are chosen to minimise the
worst static |Γ_i| / Γ_max,i. (With one fixed pelvis height and the CoM over the sole centre, HOAP-3's knee
needs 95 % of its limit standing on the turned forward foot of posture 2 — more than the planner's
10 % headroom leaves; minimised, every stance needs ≤ 83 %.) A step A → B (`Step`) is the swing from A
"placed" to B "support" (the foot A stands on — B's support — carries the robot; the other foot moves from
where A leaves it to B), then the double-support transfer from B "support" to B "placed". So the end of
every step is exactly the start of the next.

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
from safemotion.robot.proportions import proportions
from safemotion.robot.workspace import Workspace

# Table 6.1: number → (L (m), l (m), α (rad), what the thesis calls it)
TABLE_6_1 = {
    1: (0.05, 0.02, 0.0, "foot forward"),
    2: (0.05, 0.02, math.radians(30), "foot forward, turned out"),
    3: (0.0, 0.02, math.radians(30), "foot beside, turned out"),
    4: (0.0, 0.02, 0.0, "foot beside"),
}
PELVIS_HEIGHT_RANGE_M = (0.24, 0.28)  # m above the floor on HOAP-3 (0.305 m at its zero posture); × leg ratio
PELVIS_YAW_FRACTION = 0.5  # the pelvis yaw, as a fraction of the placed foot's: halfway between the feet
COM_MARGIN_M = 0.02  # the CoM at least this far inside each edge of the loaded sole (HOAP-3; × width ratio)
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
    """Why the step a → b is not in the graph (docs/SPEC.md §6.2): empty when it is.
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
    return {
        f"{a}-{b}": Step(f"{a}-{b}", table[a], table[b])
        for a in table
        for b in table
        if not rule_violations(table[a], table[b])
    }


def step(name: str) -> Step:
    graph = step_graph()
    if name not in graph:
        raise InvalidInput(f"unknown step {name!r}; expected one of {sorted(graph)}")
    return graph[name]


def sole_polygon(robot: Robot, foot: str, x: float = 0.0, y: float = 0.0, yaw: float = 0.0) -> np.ndarray:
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
    p, q = sole_polygon(robot, support), sole_polygon(robot, other, *pose)

    def inside(pt, poly):
        edges = [(poly[(i + 1) % 4] - poly[i], pt - poly[i]) for i in range(4)]
        signs = [e[0] * d[1] - e[1] * d[0] for e, d in edges]
        return all(s >= 0 for s in signs) or all(s <= 0 for s in signs)

    if any(inside(v, q) for v in p) or any(inside(v, p) for v in q):
        return 0.0
    return min(
        min(_segment_distance(v, a[i], a[(i + 1) % 4]) for v in b for i in range(4))
        for a, b in ((p, q), (q, p))
    )


def placement(robot: Robot, p: Posture, workspace: Workspace | None = None) -> tuple[float, float, float]:
    """(x, y, yaw) of the placed foot's sole frame in the support sole frame: x = L, the yaw outwards, y
    such that the gap between the soles is l (bisection on the lateral offset), L and l scaled to the robot
    (`geometry`); kept in `workspace`."""
    return Workspace.of(robot, workspace).cached(("postures.placement", p), lambda: _placement(robot, p))


def geometry(robot: Robot, p: Posture) -> tuple[float, float, float]:
    """(L (m), l (m), α (rad)) of posture `p` on `robot`: Table 6.1's L times the robot's leg ratio to HOAP-3,
    l times its sole-length ratio (a G1's feet 2 cm × its 0.68 width ratio apart collide: each foot's
    self-collision cylinder bulges 1.2 cm past its inner edge), α as it is (`robot.proportions`; HOAP-3's
    exactly the table's)."""
    scale = proportions(robot)
    return p.length_m * scale.leg, p.gap_m * scale.length, p.yaw_rad


def _placement(robot: Robot, p: Posture) -> tuple[float, float, float]:
    length, gap, turn = geometry(robot, p)
    side = -1.0 if p.support == "left" else 1.0  # the right foot lies at −y of the left one
    yaw = side * turn  # outwards: the right foot turns right (−), the left foot left (+)
    lo, hi = 0.0, 0.5 * max(1.0, proportions(robot).leg)
    for _ in range(80):
        mid = (lo + hi) / 2
        if sole_gap(robot, p.support, (length, side * mid, yaw)) < gap:
            lo = mid
        else:
            hi = mid
    return length, side * hi, yaw


def _rot_z(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def sole_centre(robot: Robot, foot: str) -> np.ndarray:
    (x0, x1), (y0, y1) = robot.soles[foot]["x"], robot.soles[foot]["y"]
    return np.array([(x0 + x1) / 2, (y0 + y1) / 2])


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
    return ca.Function(
        "posture_ik",
        [q],
        [values["swing_position"], values["swing_rotation"], values["com"], w.p, ca.reshape(w.R.T, 9, 1)],
    )


@dataclass(frozen=True)
class Stance:
    """A solved posture: joint angles (rad, leg_joints order), the CoM (x, y) and pelvis height (m) in the
    posture's support sole frame, and the worst static torque |Γ_i| / Γ_max,i with the robot on the loaded
    foot."""

    q: np.ndarray
    com_m: np.ndarray
    pelvis_height_m: float
    torque_ratio: float


def stance(robot: Robot, name: str, loaded: str, workspace: Workspace | None = None) -> Stance:
    """Posture `name` loaded on its "support" or its "placed" foot (module docstring); kept in `workspace`.
    Raises `InvalidInput` if no static configuration meets the posture's constraints."""
    ws = Workspace.of(robot, workspace)
    return ws.cached(("postures.stance", name, loaded), lambda: _best_stance(robot, name, loaded, ws))


def configuration(robot: Robot, name: str, loaded: str, workspace: Workspace | None = None) -> np.ndarray:
    """Joint angles (rad, leg_joints order) of `stance(robot, name, loaded)`."""
    return stance(robot, name, loaded, workspace).q.copy()


def transfer_path(robot: Robot, name: str, fractions, workspace: Workspace | None = None) -> np.ndarray:
    """(len(fractions), 12) static configurations of posture `name` with the CoM, the pelvis height and yaw
    moved the given fractions of the way from its "support" stance to its "placed" one (IK at each): a
    closed-chain path the transfer's first guess is fitted to."""
    ws = Workspace.of(robot, workspace)
    a, b = stance(robot, name, "support", ws), stance(robot, name, "placed", ws)
    out, guess = [], a.q
    for f in map(float, fractions):
        guess = _ik(
            robot,
            name,
            (1 - f) * a.com_m + f * b.com_m,
            (1 - f) * a.pelvis_height_m + f * b.pelvis_height_m,
            guess,
            ws,
        )
        out.append(guess)
    return np.array(out)


def _targets(robot: Robot, name: str, ws: Workspace):
    p = posture(name)
    x, y, yaw = placement(robot, p, ws)
    return p, (x, y, yaw), _rot_z(yaw), _rot_z(PELVIS_YAW_FRACTION * yaw)


def _static_torque_function(robot: Robot, foot: str) -> ca.Function:
    """q → static joint torques (N·m) with the robot standing on `foot` alone."""
    model = build_model(robot, foot)
    q, zero = model.q, ca.SX.zeros(len(robot.leg_joints))
    return ca.Function("static_tau", [q], [dict(zip(model.names, model.pointwise(q, zero, zero)))["tau"]])


def stance_bounds(robot: Robot) -> tuple[float, tuple[float, float]]:
    """(the CoM's margin inside the loaded sole (m), the pelvis height range (m)) of `robot`'s stances:
    COM_MARGIN_M times its sole-width ratio to HOAP-3, PELVIS_HEIGHT_RANGE_M times its leg ratio."""
    scale = proportions(robot)
    return COM_MARGIN_M * scale.width, (
        PELVIS_HEIGHT_RANGE_M[0] * scale.leg,
        PELVIS_HEIGHT_RANGE_M[1] * scale.leg,
    )


def _best_stance(robot: Robot, name: str, loaded: str, ws: Workspace) -> Stance:
    """The stance with the most torque headroom: IPOPT minimises t ≥ |Γ_i(q)| / Γ_max,i (static, on the
    loaded foot) subject to the placed sole exactly at the placement, the pelvis upright at its yaw, its
    height in PELVIS_HEIGHT_RANGE_M, the CoM at least COM_MARGIN_M inside every edge of the loaded sole and
    every joint JOINT_ROOM inside its limits; plus 0.1 × the mean squared ratio (every joint's load, not
    only the worst's) and 10·|CoM − sole centre|² (m²), so that the optimum is unique.
    Then polished by the least-squares IK (`_ik`) to IK_TOLERANCE."""
    if loaded not in ("support", "placed"):
        raise InvalidInput(f"loaded must be 'support' or 'placed', got {loaded!r}")
    p, (x, y, yaw), target_r, pelvis_r = _targets(robot, name, ws)
    foot = p.support if loaded == "support" else p.placed
    f = ws.cached(("postures.ik", p.support), lambda: _ik_function(robot, p.support))
    tau_f = ws.cached(("postures.static_torque", foot), lambda: _static_torque_function(robot, foot))
    n = len(robot.leg_joints)
    q, t = ca.SX.sym("q", n), ca.SX.sym("t")
    pos, rot, com, pp, pr = f(q)
    r, rp = ca.reshape(rot, 3, 3).T, ca.reshape(pr, 3, 3).T
    flat_and_turned = ca.vertcat(r[0, 2], r[1, 2], r[1, 0] * target_r[0, 0] - r[0, 0] * target_r[1, 0])
    upright = ca.vertcat(rp[0, 2], rp[1, 2], rp[1, 0] * pelvis_r[0, 0] - rp[0, 0] * pelvis_r[1, 0])
    if loaded == "support":
        com_sole = com[:2]
    else:  # in the placed sole's frame
        com_sole = ca.mtimes(ca.DM(target_r[:2, :2]).T, com[:2] - ca.DM([x, y]))
    (x0, x1), (y0, y1) = robot.soles[foot]["x"], robot.soles[foot]["y"]
    margin, (h0, h1) = stance_bounds(robot)
    ratio = tau_f(q) / ca.DM(robot.limit_array("tau_max"))
    g = ca.vertcat(pos - ca.DM([x, y, 0.0]), flat_and_turned, upright, com_sole, pp[2], ratio - t, ratio + t)
    m = margin + 1e-7  # IPOPT meets bounds to ~1e-8: a little inside, so the margin holds exactly
    inf = np.full(n, np.inf)
    lbg = np.r_[np.zeros(9), x0 + m, y0 + m, h0, -inf, np.zeros(n)]
    ubg = np.r_[np.zeros(9), x1 - m, y1 - m, h1, np.zeros(n), inf]
    cost = t + 0.1 * ca.sumsqr(ratio) / n + 10.0 * ca.sumsqr(com_sole - ca.DM(sole_centre(robot, foot)))
    solver = ca.nlpsol(
        "stance",
        "ipopt",
        {"x": ca.vertcat(q, t), "f": cost, "g": g},
        {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False, "ipopt.tol": 1e-10},
    )
    lo, hi = robot.limit_array("q_min") + JOINT_ROOM, robot.limit_array("q_max") - JOINT_ROOM
    if np.any(lo >= hi):
        raise InvalidInput(
            f"joints {[j for j, a, b in zip(robot.leg_joints, lo, hi) if a >= b]} have less than "
            f"2 × {JOINT_ROOM} rad of range: no posture keeps {JOINT_ROOM} rad inside their limits"
        )
    inner = 1e-4  # rad: room for the polish below to stay JOINT_ROOM inside
    sol = solver(
        x0=np.r_[np.clip(_first_guess(robot), lo, hi), 1.0],
        lbx=np.r_[lo + inner, 0.0],
        ubx=np.r_[hi - inner, np.inf],
        lbg=lbg,
        ubg=ubg,
    )
    status = solver.stats()["return_status"]
    if status not in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
        raise InvalidInput(
            f"posture {name} ({loaded}) is unreachable by {robot.name}: no static configuration "
            f"with the CoM {margin:.4g} m inside the sole and the pelvis at {h0:.4g}–{h1:.4g} m ({status})"
        )
    q_best = np.asarray(sol["x"]).ravel()[:n]
    _, _, com_v, pp_v, _ = (np.asarray(v).ravel() for v in f(q_best))
    q_exact = _ik(robot, name, com_v[:2], float(pp_v[2]), q_best, ws)
    ratio_v = np.abs(np.asarray(tau_f(q_exact)).ravel()) / robot.limit_array("tau_max")
    return Stance(q_exact, com_v[:2].copy(), float(pp_v[2]), float(ratio_v.max()))


def _first_guess(robot: Robot) -> np.ndarray:
    """The stance optimiser's start (rad, leg_joints order): the robot's "stand" posture when its knees are
    bent in it; else (HOAP-3's stand is straight) knees bent 0.5 rad, hips and ankles −0.25 rad, for joints
    named as HOAP-3's; else the zero posture."""
    stand = robot.posture("stand")
    if stand is not None and np.any(np.asarray(stand) != 0.0):
        return np.asarray(stand, float)
    guess = np.zeros(len(robot.leg_joints))
    idx = {j: i for i, j in enumerate(robot.leg_joints)}
    for side in ("r", "l"):
        for joint, angle in (("hip_pitch", -0.25), ("knee", 0.5), ("ankle_pitch", -0.25)):
            if f"{side}_{joint}" in idx:
                guess[idx[f"{side}_{joint}"]] = angle
    return guess


def _ik(
    robot: Robot, name: str, com_target: np.ndarray, pelvis_height: float, guess: np.ndarray, ws: Workspace
) -> np.ndarray:
    """Least-squares IK of posture `name`: both soles flat at the placement, the CoM (x, y) at `com_target`
    and the pelvis upright at `pelvis_height` (m, support sole frame) and its yaw; raises `InvalidInput` if
    the residual exceeds IK_TOLERANCE or a joint ends within JOINT_ROOM of its limits."""
    p, (x, y, _), target_r, pelvis_r = _targets(robot, name, ws)
    f = ws.cached(("postures.ik", p.support), lambda: _ik_function(robot, p.support))
    jf = ws.cached(("postures.ik_jacobian", p.support), lambda: _ik_jacobian(f, len(robot.leg_joints)))
    sel = np.r_[0:3, 3:12, 12:14, 17, 18:27]

    def residual(q):
        pos, rot, com, pp, pr = (np.asarray(v).ravel() for v in f(q))
        return np.concatenate(
            [
                pos - [x, y, 0.0],
                rot - target_r.ravel(),
                com[:2] - com_target,
                [pp[2] - pelvis_height],
                pr - pelvis_r.ravel(),
            ]
        )

    lo, hi = robot.limit_array("q_min"), robot.limit_array("q_max")
    sol = least_squares(
        residual,
        np.clip(guess, lo + 1e-6, hi - 1e-6),
        jac=lambda q: np.asarray(jf(q))[sel],
        bounds=(lo, hi),
        xtol=1e-15,
        ftol=1e-15,
        gtol=1e-15,
        max_nfev=2000,
    )
    q = sol.x
    err = np.abs(residual(q)).max()
    if not np.isfinite(err) or err > IK_TOLERANCE:
        raise InvalidInput(
            f"posture {name} is unreachable by {robot.name}: IK residual {err:.2e} (m, rad) "
            f"with the CoM at {np.round(com_target, 4).tolist()} m, pelvis at {pelvis_height:.4f} m"
        )
    if np.any(q < lo + JOINT_ROOM) or np.any(q > hi - JOINT_ROOM):
        bad = [robot.leg_joints[i] for i in np.flatnonzero((q < lo + JOINT_ROOM) | (q > hi - JOINT_ROOM))]
        raise InvalidInput(f"posture {name} needs joints {bad} within {JOINT_ROOM} rad of their limits")
    return q


def _ik_jacobian(f: ca.Function, n: int) -> ca.Function:
    q = ca.SX.sym("q", n)
    return ca.Function("posture_ik_jacobian", [q], [ca.jacobian(ca.vertcat(*f(q)), q)])


def placement_pose(robot: Robot, name: str, workspace: Workspace | None = None) -> np.ndarray:
    """(12,) the placed sole's position (m) then rotation row-major in the support sole frame — the
    double-support chain target of the transfer that ends a step in posture `name`."""
    x, y, yaw = placement(robot, posture(name), workspace)
    return np.r_[x, y, 0.0, _rot_z(yaw).ravel()]
