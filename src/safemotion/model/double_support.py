"""Double support (SPEC §3, annex C): both soles flat and fixed; the dynamics give the total ground wrench, a
closed-form smooth split gives each foot's share, and the torques follow from the split.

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
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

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
    "corners_departing": 4,  # N, normal corner forces (sole_corners order: toe_left, toe_right, heel_left, heel_right)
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


def build_double_support(robot: Robot, departing: str = "right") -> DoubleSupportModel:
    """SX model of double support with the tree rooted at the `departing` sole (see module)."""
    departing = check_foot(departing)
    arriving = "left" if departing == "right" else "right"
    tree = support_tree(robot, departing)
    n = len(robot.leg_joints)
    q, dq, ddq, k = ca.SX.sym("q", n), ca.SX.sym("dq", n), ca.SX.sym("ddq", n), ca.SX.sym("K")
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

    f_dep, f_arr = (1 - k) * force, k * force
    p3_dep, p3_arr = ca.vertcat(cop_dep, 0), ca.vertcat(cop_arr, 0)
    rest = moment[2] - ca.cross(p3_dep, f_dep)[2] - ca.cross(p3_arr, f_arr)[2]  # free yaw moments, shared
    m_dep = ca.cross(p3_dep, f_dep) + ca.vertcat(0, 0, (1 - k) * rest)  # about the world origin
    m_arr_world = ca.cross(p3_arr - p_arr, f_arr) + ca.vertcat(0, 0, k * rest)  # about the arriving sole origin
    f_arr_sole = ca.mtimes(r_arr.T, f_arr)
    m_arr_sole = ca.mtimes(r_arr.T, m_arr_world)

    # The arriving foot's wrench on its body (body frame, at the body origin), then the RNEA with it.
    r_s, p_s = ca.DM(tree.swing_sole.rotation), ca.DM(tree.swing_sole.translation)
    f_body = ca.mtimes(r_s, f_arr_sole)
    m_body = ca.mtimes(r_s, m_arr_sole) + ca.cross(p_s, f_body)
    loaded = rnea(tree, q, dq, ddq, external={tree.swing_body: (f_body, m_body)})
    tau = ca.vertcat(*loaded.tau)

    # the arriving foot's CoP on its own sole plane, from its wrench (= R_arrᵀ (CoP − p_arr) when it is flat)
    cop_arr_local = ca.vertcat(-m_arr_sole[1], m_arr_sole[0]) / f_arr_sole[2]
    outputs = {"tau": tau, "wrench_total": ca.vertcat(force, moment),
               "wrench_departing": ca.vertcat(f_dep, m_dep),  # departing sole frame = world
               "wrench_arriving": ca.vertcat(f_arr_sole, m_arr_sole),
               "cop_departing": cop_dep, "cop_arriving": cop_arr, "zmp": zmp,
               "corners_departing": _bilinear(cop_dep, sole_d, (1 - k) * fz),
               "corners_arriving": _bilinear(cop_arr_local, sole_a, k * fz),
               "arriving_position": p_arr, "arriving_rotation": ca.reshape(r_arr.T, 9, 1),
               "departing_from_rnea": ca.vertcat(loaded.root_force, loaded.root_moment)}
    names = list(QUANTITIES) + ["departing_from_rnea"]
    pointwise = ca.Function("double_support", [q, dq, ddq, k], [outputs[n] for n in names],
                            ["q", "dq", "ddq", "K"], names)
    return DoubleSupportModel(robot, departing, q, dq, ddq, k, outputs, pointwise)


def evaluate_double_support(model: DoubleSupportModel, q, dq, ddq, load) -> dict[str, np.ndarray]:
    """Every quantity at one state (arrays (12,)) and load fraction K (CasADi VM; for checks and plots)."""
    values = model.pointwise(q, dq, ddq, load)
    names = list(QUANTITIES) + ["departing_from_rnea"]
    return {n: np.asarray(v).ravel() for n, v in zip(names, values)}
