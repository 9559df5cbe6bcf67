"""Double support (docs/SPEC.md §3.4, annex C): both soles flat and fixed; the dynamics give the total
ground wrench, a closed-form smooth split gives each foot's share, and the torques follow from the split.

The split (ours, with the thesis's properties), for a load fraction K ∈ [0, 1] on the *arriving* foot (the
one that was swinging; K(t) is the task's ramp), all in the world = support sole frame:
- normal loads F_z,arr = K·F_z, F_z,dep = (1 − K)·F_z; tangential forces in the same proportion;
- centres of pressure: each foot's CoP sits at the same offset δ from its sole's centre, δ = ZMP − m with
  m = (1 − K)·c_dep + K·c_arr — so the combined CoP, (1 − K)·CoP_dep + K·CoP_arr, is the ZMP;
- the free yaw moments about the two CoPs share what is left of M_z in the same proportion;
- the four normal corner forces of each foot are its load times the bilinear weights of its CoP in the
  sole rectangle ((1−u)(1−v), u(1−v), (1−u)v, uv): they sum to the load, put its CoP where it is, and are
  all ≥ 0 exactly when the CoP lies in the sole.
The torques come from the support-rooted RNEA with the arriving foot's wrench as an external force on it,
so the support foot's wrench from that RNEA equals the departing foot's share (a check, in the tests).
The closed chain (the arriving foot must not move) is a constraint on the motion, not built in here.

For the constraints, each foot's wrench is also given per unit of its load share (its wrench divided by
(1 − K) or K): the same cone membership where the share is positive, defined where it vanishes, so the
contact rows of a foot that carries nothing still ask its CoP to lie in its sole (conservative).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from safemotion.model.quantities import QUANTITIES as SINGLE
from safemotion.model.quantities import SymbolicModel, build_model, swing_kinematics
from safemotion.model.rnea import rnea
from safemotion.robot.load import Robot, check_foot
from safemotion.robot.tree import support_tree

QUANTITIES = {
    "tau": 12,  # N·m, leg_joints order
    "wrench_total": 6,  # ground on the robot: F (N), M (N·m) at the support sole origin, world frame
    "wrench_departing": 6,  # ground on the support (departing) foot at its sole origin, its sole frame
    "wrench_arriving": 6,  # ground on the arriving foot at its sole origin, its sole frame
    "cop_departing": 2,  # m, world frame
    "cop_arriving": 2,
    "zmp": 2,  # m, world frame
    # N, normal corner forces (sole_corners order: toe_left, toe_right, heel_left, heel_right)
    "corners_departing": 4,
    "corners_arriving": 4,
    "arriving_position": 3,  # m, arriving sole origin in the world frame
    "arriving_rotation": 9,  # world ← arriving sole, row-major
}


def smooth_ramp(tau):
    """K(τ) = 3τ² − 2τ³: 0 → 1 with zero slope at both ends (the load moves at rest at both ends)."""
    return tau * tau * (3 - 2 * tau)


def _bilinear(cop, sole, fz):
    (x0, x1), (y0, y1) = sole["x"], sole["y"]
    u, v = (cop[0] - x0) / (x1 - x0), (cop[1] - y0) / (y1 - y0)
    # sole_corners order: toe_left (x1, y1), toe_right (x1, y0), heel_left (x0, y1), heel_right (x0, y0)
    return ca.vertcat(fz * u * v, fz * u * (1 - v), fz * (1 - u) * v, fz * (1 - u) * (1 - v))


@dataclass
class DoubleSupportModel:
    robot: Robot
    departing: str  # the support foot of the tree (the one the weight leaves)
    q: ca.SX
    dq: ca.SX
    ddq: ca.SX
    load: ca.SX  # K, the arriving foot's share of the normal load
    outputs: dict
    pointwise: ca.Function

    @property
    def arriving(self) -> str:
        return "left" if self.departing == "right" else "right"


def _split(robot: Robot, tree, departing: str, q, dq, ddq, k) -> dict:
    """Every double-support quantity (module docstring) as SX, for load fraction `k` on the arriving foot."""
    arriving = "left" if departing == "right" else "right"
    free = rnea(tree, q, dq, ddq)
    force, moment = free.root_force, free.root_moment  # total ground wrench, world, at the origin
    fz = force[2]
    zmp = ca.vertcat(-moment[1] / fz, moment[0] / fz)

    body = free.world[tree.swing_body]
    r_arr = ca.mtimes(body.R, ca.DM(tree.swing_sole.rotation))  # world ← arriving sole
    p_arr = ca.mtimes(body.R, ca.DM(tree.swing_sole.translation)) + body.p
    sole_d, sole_a = robot.soles[departing], robot.soles[arriving]
    c_dep = ca.DM([(sole_d["x"][0] + sole_d["x"][1]) / 2, (sole_d["y"][0] + sole_d["y"][1]) / 2, 0.0])
    c_arr_local = ca.DM([(sole_a["x"][0] + sole_a["x"][1]) / 2, (sole_a["y"][0] + sole_a["y"][1]) / 2, 0.0])
    c_arr = ca.mtimes(r_arr, c_arr_local) + p_arr
    centre = (1 - k) * c_dep[:2] + k * c_arr[:2]
    delta = zmp - centre
    cop_dep, cop_arr = c_dep[:2] + delta, c_arr[:2] + delta
    p3_dep, p3_arr = ca.vertcat(cop_dep, 0), ca.vertcat(cop_arr, 0)
    # free yaw moment left once both feet's forces act at their CoPs, shared in proportion to the loads
    rest = moment[2] - ca.cross((1 - k) * p3_dep + k * p3_arr, force)[2]
    yaw = ca.vertcat(0, 0, rest)
    # each foot's wrench per unit of its load share (defined at K = 0 and 1; the same cone membership)
    unit_dep = ca.vertcat(force, ca.cross(p3_dep, force) + yaw)  # departing sole frame = world
    f_arr_unit = ca.mtimes(r_arr.T, force)
    m_arr_unit = ca.mtimes(r_arr.T, ca.cross(p3_arr - p_arr, force) + yaw)  # about the arriving sole origin
    f_arr_sole, m_arr_sole = k * f_arr_unit, k * m_arr_unit

    # The arriving foot's wrench on its body (body frame, at the body origin), then the RNEA with it.
    r_s, p_s = ca.DM(tree.swing_sole.rotation), ca.DM(tree.swing_sole.translation)
    f_body = ca.mtimes(r_s, f_arr_sole)
    m_body = ca.mtimes(r_s, m_arr_sole) + ca.cross(p_s, f_body)
    loaded = rnea(tree, q, dq, ddq, external={tree.swing_body: (f_body, m_body)})
    tau = ca.vertcat(*loaded.tau)

    # the arriving foot's CoP on its own sole plane, from its wrench (= R_arrᵀ (CoP − p_arr) when it is flat)
    cop_arr_local = ca.vertcat(-m_arr_unit[1], m_arr_unit[0]) / f_arr_unit[2]
    return {
        "tau": tau,
        "wrench_total": ca.vertcat(force, moment),
        "wrench_departing": (1 - k) * unit_dep,
        "wrench_arriving": ca.vertcat(f_arr_sole, m_arr_sole),
        "cop_departing": cop_dep,
        "cop_arriving": cop_arr,
        "zmp": zmp,
        "corners_departing": _bilinear(cop_dep, sole_d, (1 - k) * fz),
        "corners_arriving": _bilinear(cop_arr_local, sole_a, k * fz),
        "arriving_position": p_arr,
        "arriving_rotation": ca.reshape(r_arr.T, 9, 1),
        "departing_from_rnea": ca.vertcat(loaded.root_force, loaded.root_moment),
        "unit_departing": unit_dep,
        "unit_arriving": ca.vertcat(f_arr_unit, m_arr_unit),
        "_free": free,
    }


def build_double_support(robot: Robot, departing: str = "right") -> DoubleSupportModel:
    """SX model of double support with the tree rooted at the `departing` sole, K a plain input (see
    module)."""
    departing = check_foot(departing)
    tree = support_tree(robot, departing)
    n = len(robot.leg_joints)
    q, dq, ddq, k = ca.SX.sym("q", n), ca.SX.sym("dq", n), ca.SX.sym("ddq", n), ca.SX.sym("K")
    outputs = _split(robot, tree, departing, q, dq, ddq, k)
    names = list(QUANTITIES) + ["departing_from_rnea"]
    pointwise = ca.Function(
        "double_support", [q, dq, ddq, k], [outputs[n] for n in names], ["q", "dq", "ddq", "K"], names
    )
    return DoubleSupportModel(robot, departing, q, dq, ddq, k, outputs, pointwise)


def evaluate_double_support(model: DoubleSupportModel, q, dq, ddq, load) -> dict[str, np.ndarray]:
    """Every quantity at one state (arrays (12,)) and load fraction K (CasADi VM; for checks and plots)."""
    values = model.pointwise(q, dq, ddq, load)
    names = list(QUANTITIES) + ["departing_from_rnea"]
    return {n: np.asarray(v).ravel() for n, v in zip(names, values)}


# the double-support outputs of a SymbolicModel beyond single support's names
EXTRA = (
    "load",
    "unit_arriving",
    "wrench_departing",
    "wrench_arriving",
    "cop_departing",
    "cop_arriving",
    "corners_departing",
    "corners_arriving",
)


def ramp_coefficients(n_coefficients: int, ends: tuple[str, str] = ("rest", "rest")) -> np.ndarray:
    """(Ns,) B-spline coefficients of the load ramp K(τ): 0 → 1, nondecreasing (the coefficients are), zero
    slope at both ends, exact on the spline's spans like every trajectory of the family. At rest ends
    (0, 0, …, 1, 1), evenly spaced in between (Ns = 5: (0, 0, ½, 1, 1)); a free end holds three equal
    control points instead of one (its K̇ and K̈ vanish there too)."""
    if n_coefficients < 4:
        raise ValueError("a load ramp with zero end slopes needs Ns ≥ 4")
    head = [0.0] if ends[0] == "rest" else [0.0, 0.0]  # with the ramp's own first 0: 2 or 3 zeros
    tail = [1.0] if ends[1] == "rest" else [1.0, 1.0]
    middle = n_coefficients - len(head) - len(tail)
    if middle < 2:
        raise ValueError(f"a load ramp with ends {ends} needs Ns ≥ {len(head) + len(tail) + 2}")
    return np.r_[head, np.linspace(0.0, 1.0, middle), tail]


def double_support_model(
    robot: Robot, departing: str, chain_target, n_coefficients: int, ends: tuple[str, str] = ("rest", "rest")
) -> SymbolicModel:
    """The double-support model as a `SymbolicModel` for planning and certification: its window input is
    (K(τ), target of the arriving sole: position (3, m) then rotation row-major (9), departing sole frame);
    K is the load ramp (`ramp_coefficients`). Outputs: single support's names with "wrench" the departing
    foot's wrench per unit load share (world = departing sole frame), "swing_*" the arriving sole, "fz",
    "friction", "zmp" of the total wrench, torques from the split; then `EXTRA`."""
    departing = check_foot(departing)
    target = np.asarray(chain_target, float).ravel()
    if target.shape != (12,) or not np.all(np.isfinite(target)):
        raise ValueError(
            f"chain target must be 12 finite numbers (position, rotation row-major), got {chain_target!r}"
        )
    tree = support_tree(robot, departing)
    n = len(robot.leg_joints)
    q, dq, ddq = ca.SX.sym("q", n), ca.SX.sym("dq", n), ca.SX.sym("ddq", n)
    window = ca.SX.sym("window", 13)
    k = window[0]
    out = _split(robot, tree, departing, q, dq, ddq, k)
    force = out["wrench_total"][:3]
    kin = swing_kinematics(robot, tree, out["_free"], departing)
    outputs = {
        "tau": out["tau"],
        "wrench": out["unit_departing"],
        "zmp": out["zmp"],
        "friction": force[0] ** 2 + force[1] ** 2 - robot.mu**2 * force[2] ** 2,
        "fz": force[2],
        **kin,
        "power": ca.sum1(robot.motor_coefficient * out["tau"] ** 2 + out["tau"] * dq),
        "load": k,
        **{name: out[name] for name in EXTRA[1:]},
    }
    names = tuple(SINGLE) + EXTRA
    pointwise = ca.Function(
        "double_support_pointwise",
        [q, dq, ddq, window],
        [outputs[m] for m in names],
        ["q", "dq", "ddq", "window"],
        list(names),
    )
    return SymbolicModel(
        robot=robot,
        support=departing,
        tree=tree,
        q=q,
        dq=dq,
        ddq=ddq,
        outputs=outputs,
        pointwise=pointwise,
        window=window,
        names=names,
        window_coefficients=ramp_coefficients(n_coefficients, ends),
        constants=target,
        window_input=True,
    )


def model_for(robot: Robot, support: str, n_coefficients: int, task: dict | None = None) -> SymbolicModel:
    """The model a motion (or task) with description `task` is planned and certified with: single support
    on `support`, or double support moving the weight off `support` when `task["phase"] == "double"`."""
    if task and task.get("phase", "single") == "double":
        if "chain_target" not in task:
            raise ValueError("a double-support task description needs its 'chain_target'")
        ends = tuple(task.get("ends", ("rest", "rest")))
        return double_support_model(robot, support, task["chain_target"], n_coefficients, ends)
    return build_model(robot, support)
