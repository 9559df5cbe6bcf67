"""Every model quantity of docs/SPEC.md §3 as CasADi SX functions of (q, q̇, q̈) and, through the B-spline,
of (X, t).

Frames: world = support sole frame (x forward, y left, z up, origin on the ground at the sole
reference point). The wrench is the ground's action on the support foot, at that origin, so the ZMP
is p_x = −M_y/F_z, p_y = M_x/F_z (the ankle height d of docs/SPEC.md §3.6 is already folded into the moment).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from safemotion.model.rnea import rnea
from safemotion.robot.load import Robot
from safemotion.robot.tree import SupportTree, support_tree
from safemotion.trajectory.bspline import AT_REST, SplineBasis

# name → size; the order of the outputs of every model Function.
QUANTITIES = {
    "tau": 12,  # N·m, leg_joints order
    "wrench": 6,  # ground on support foot: F (N), M (N·m), support sole frame
    "zmp": 2,  # m, support sole frame
    "friction": 1,  # F_x² + F_y² − μ² F_z², N²  (≤ 0: no slipping)
    "fz": 1,  # N (> 0: the contact pushes)
    "swing_position": 3,  # m, swing sole frame origin in the support sole frame
    "swing_rotation": 9,  # rotation support←swing sole, row-major
    "swing_velocity": 3,  # m/s, of the swing sole origin, world frame
    "swing_angular_velocity": 3,  # rad/s, world frame
    "collision_distance": 1,  # m, ‖O₁−O₂‖_xy − R₁ − R₂ of the foot cylinders (≥ 0: no self-collision)
    "power": 1,  # W, electric power Σ k Γ² + Γ q̇
    "com": 3,  # m, centre of mass in the support sole frame
}
TRAJECTORY = {"q": 12, "dq": 12, "ddq": 12}


def cylinder_centre(robot: Robot, foot: str) -> np.ndarray:
    """Centre (m, sole frame, z = 0) of the foot's self-collision cylinder: its arc passes through
    the two inner corners of the sole, so the whole sole lies inside the cylinder (conservative)."""
    sole = robot.soles[foot]
    (x0, x1), (y0, y1) = sole["x"], sole["y"]
    r, half = robot.collision_radius, (x1 - x0) / 2
    offset = math.sqrt(r * r - half * half)
    y = y1 - offset if foot == "right" else y0 + offset  # inner edge: +y for the right foot
    return np.array([(x0 + x1) / 2, y, 0.0])


@dataclass
class SymbolicModel:
    """The model of one robot standing on one support foot: SX expressions and Functions."""

    robot: Robot
    support: str
    tree: SupportTree
    q: ca.SX
    dq: ca.SX
    ddq: ca.SX
    outputs: dict[str, ca.SX]
    pointwise: ca.Function = field(repr=False)
    window: ca.SX = field(default_factory=lambda: ca.SX.sym("window"), repr=False)  # (w(τ), constants…)
    theta: ca.SX | None = field(
        default=None, repr=False
    )  # uncertain inertial parameters (inputs of pointwise)
    theta_names: tuple[str, ...] = ()
    names: tuple[str, ...] = tuple(QUANTITIES)  # the outputs of pointwise, in order
    window_coefficients: np.ndarray | None = None  # B-spline coefficients of w(τ); None: the swing window
    constants: np.ndarray = field(
        default_factory=lambda: np.zeros(0)
    )  # the task's numbers after w in `window`
    window_input: bool = False  # pointwise takes `window` as its last input (double support: w = the load K)

    @property
    def sizes(self) -> dict[str, int]:
        return {n: self.pointwise.size1_out(i) for i, n in enumerate(self.names)}

    def state_quantities(self, q, dq, ddq, theta=None, window=None) -> list:
        """pointwise(q, q̇, q̈[, θ][, window]): every quantity, with the uncertain model's parameters when it
        has them and the window vector when it takes it."""
        args = [q, dq, ddq]
        if self.theta is not None:
            args.append(self.theta if theta is None else theta)
        if self.window_input:
            args.append(self.window if window is None else window)
        return self.pointwise(*args)

    def values(self, q=None, dq=None, ddq=None, window=None, theta=None) -> dict:
        """Every quantity by name, plus q, dq, ddq, window (w(τ), a scalar) and constants (default: the
        model's own symbols)."""
        q, dq, ddq = (
            (self.q if q is None else q),
            (self.dq if dq is None else dq),
            (self.ddq if ddq is None else ddq),
        )
        window = self.window if window is None else window
        out = dict(zip(self.names, self.state_quantities(q, dq, ddq, theta, window)))
        out.update(q=q, dq=dq, ddq=ddq, window=window[0], constants=window[1:])
        return out

    def window_spline(self, basis: SplineBasis) -> np.ndarray:
        """(Ns,) coefficients of w(τ) in `basis`."""
        return (
            basis.window_coefficients
            if self.window_coefficients is None
            else np.asarray(self.window_coefficients)
        )

    def window_values(
        self, basis: SplineBasis, tau: np.ndarray, matrix: np.ndarray | None = None
    ) -> np.ndarray:
        """(1 + constants, N) numeric window input at τ (N,); `matrix` = basis.matrix(τ) if already at
        hand."""
        tau = np.atleast_1d(np.asarray(tau, float))
        m = basis.matrix(tau) if matrix is None else matrix
        return np.vstack(
            [m @ self.window_spline(basis), np.repeat(self.constants[:, None], tau.size, axis=1)]
        )

    def window_of(self, w, constants: ca.SX | None = None) -> ca.SX:
        """The window input for a value (SX or number) of w(τ); `constants`: symbols standing for the task's
        numbers (default: the numbers themselves)."""
        if constants is not None:
            return ca.vertcat(w, constants)
        return ca.vertcat(w, ca.DM(self.constants)) if self.constants.size else ca.vertcat(w)

    @property
    def swing(self) -> str:
        return "left" if self.support == "right" else "right"

    def trajectory_expressions(
        self, basis: SplineBasis, x: ca.SX, t: ca.SX, constants: ca.SX | None = None
    ) -> dict[str, ca.SX]:
        """Every quantity at time t (s) for spline parameters X = (coefficients row-major, T); `constants` as
        in `window_of`."""
        n, ns = len(self.robot.leg_joints), basis.n_coefficients
        p = ca.reshape(x[: n * ns], ns, n).T  # (n, Ns): row j = joint j
        duration = x[n * ns]
        tau = t / duration
        polys = basis.span_polynomials  # (spans, 4, Ns)
        u = basis.breakpoints
        conds = [tau < u[k + 1] for k in range(basis.n_spans - 1)]
        q, dq, ddq = [], [], []
        for j in range(n):
            pj = p[j, :].T
            coeff = [
                [ca.mtimes(ca.DM(polys[k, d][None, :]), pj) for d in range(4)] for k in range(basis.n_spans)
            ]

            def select(poly):
                expr = poly(basis.n_spans - 1)
                for k in range(basis.n_spans - 2, -1, -1):
                    expr = ca.if_else(conds[k], poly(k), expr)
                return expr

            def s(k):
                return tau - u[k]

            # each lambda is called by `select` at once, in this iteration: c=coeff binds it explicitly (B023)
            q.append(
                select(lambda k, c=coeff: ((c[k][3] * s(k) + c[k][2]) * s(k) + c[k][1]) * s(k) + c[k][0])
            )
            dq.append(
                select(lambda k, c=coeff: (3 * c[k][3] * s(k) + 2 * c[k][2]) * s(k) + c[k][1]) / duration
            )
            ddq.append(select(lambda k, c=coeff: 6 * c[k][3] * s(k) + 2 * c[k][2]) / duration**2)
        pw = ca.DM(self.window_spline(basis))
        wc = [
            [float(ca.mtimes(ca.DM(polys[k, d][None, :]), pw)) for d in range(4)]
            for k in range(basis.n_spans)
        ]
        window = select(lambda k: ((wc[k][3] * s(k) + wc[k][2]) * s(k) + wc[k][1]) * s(k) + wc[k][0])
        return self.values(
            ca.vertcat(*q), ca.vertcat(*dq), ca.vertcat(*ddq), self.window_of(window, constants)
        )

    def span_expressions(
        self, basis: SplineBasis, x: ca.SX, s: ca.SX, span: ca.SX, theta=None
    ) -> dict[str, ca.SX]:
        """Every quantity on one knot span, without branches (for interval analysis).

        `span` (4·Ns,) holds that span's polynomial matrix `basis.span_polynomials[k]` row-major, `s` is
        τ − u_k ∈ [0, 1/(Ns+1)] (normalised time since the span's start): q = Σ_d (A_d p) s^d.
        """
        n, ns = len(self.robot.leg_joints), basis.n_coefficients
        p = ca.reshape(x[: n * ns], ns, n)  # (Ns, n): column j = joint j
        duration = x[n * ns]
        a = ca.reshape(span, ns, 4).T  # (4, Ns)
        c = [ca.mtimes(a[d, :], p).T for d in range(4)]  # (n,) coefficient of s^d per joint
        q = ((c[3] * s + c[2]) * s + c[1]) * s + c[0]
        dq = ((3 * c[3] * s + 2 * c[2]) * s + c[1]) / duration
        ddq = (6 * c[3] * s + 2 * c[2]) / duration**2
        w = [ca.mtimes(a[d, :], ca.DM(self.window_spline(basis))) for d in range(4)]
        return self.values(q, dq, ddq, self.window_of(((w[3] * s + w[2]) * s + w[1]) * s + w[0]), theta)

    def energy_expression(self, basis: SplineBasis, x: ca.SX, nodes_per_span: int = 8) -> ca.SX:
        """Electric energy E = ∫₀ᵀ Σ (k Γ² + Γ q̇) dt (J) by Gauss–Legendre quadrature on each knot span
        (the integrand is smooth within a span; q̈, hence Γ, may jump at the knots)."""
        nodes, weights = np.polynomial.legendre.leggauss(nodes_per_span)
        duration = x[-1]
        total = 0
        for k in range(basis.n_spans):
            u0, u1 = basis.breakpoints[k], basis.breakpoints[k + 1]
            span = ca.DM(basis.span_polynomials[k].ravel())
            for node, weight in zip(nodes, weights):
                s = (node + 1) / 2 * (u1 - u0)
                power = self.span_expressions(basis, x, ca.SX(s), span)["power"]
                total += weight * (u1 - u0) / 2 * power
        return duration * total

    def energy_function(
        self, n_coefficients: int, nodes_per_span: int = 8, ends: tuple[str, str] = AT_REST
    ) -> ca.Function:
        """Function X → electric energy (J) of the motion with parameters X (its spline `ends`)."""
        x = ca.SX.sym("X", len(self.robot.leg_joints) * n_coefficients + 1)
        return ca.Function(
            "energy",
            [x],
            [self.energy_expression(SplineBasis(n_coefficients, ends), x, nodes_per_span)],
            ["X"],
            ["energy"],
        )

    def trajectory_function(
        self, n_coefficients: int, constants_input: bool = False, ends: tuple[str, str] = AT_REST
    ) -> ca.Function:
        """Function (X, t) → every quantity of QUANTITIES then q, dq, ddq, for Ns = n_coefficients; with
        `constants_input`, (X, t, constants): the task's numbers an input instead of built in (one function
        for every task of the model's kind); `ends`: the spline's ends (trajectory.bspline)."""
        basis = SplineBasis(n_coefficients, ends)
        x = ca.SX.sym("X", len(self.robot.leg_joints) * n_coefficients + 1)
        t = ca.SX.sym("t")
        inputs, input_names = [x, t], ["X", "t"]
        if constants_input:
            inputs.append(ca.SX.sym("constants", self.constants.size))
            input_names.append("constants")
        out = self.trajectory_expressions(basis, x, t, inputs[2] if constants_input else None)
        names = list(self.names) + list(TRAJECTORY)
        return ca.Function("at_time", inputs, [out[k] for k in names], input_names, names)


def inertial_parameters(tree: SupportTree) -> tuple[ca.SX, tuple[str, ...], dict]:
    """θ = per body (tree bodies, then the root): relative mass change δm and CoM offset δc (m, body frame);
    returns (θ, names, inertial) with inertial[body] = (m (1 + δm), c + δc, I_c (1 + δm)) — a body whose
    mass changes uniformly keeps its shape: its inertia about the CoM scales with it."""
    bodies = [(b.name, b.mass, b.com, b.inertia) for b in tree.bodies]
    bodies.append((tree.root_name, tree.root_mass, tree.root_com, tree.root_inertia))
    theta = ca.SX.sym("theta", 4 * len(bodies))
    names, inertial = [], {}
    for k, (name, mass, com, inertia) in enumerate(bodies):
        dm, dc = theta[4 * k], theta[4 * k + 1 : 4 * k + 4]
        inertial[name] = (mass * (1 + dm), ca.SX(ca.DM(com)) + dc, ca.SX(ca.DM(inertia)) * (1 + dm))
        names += [f"mass[{name}]", f"com_x[{name}]", f"com_y[{name}]", f"com_z[{name}]"]
    return theta, tuple(names), inertial


def swing_kinematics(
    robot: Robot, tree: SupportTree, res, support: str, inertial: dict | None = None
) -> dict:
    """The swing sole's pose and velocity, the feet's self-collision distance and the CoM (QUANTITIES'
    names) from an RNEA pass `res` over the support-rooted `tree`."""
    inertial = inertial or {}
    swing = tree.swing_body
    world_swing = res.world[swing]
    sole = tree.swing_sole
    r_sole = ca.mtimes(world_swing.R, ca.DM(sole.rotation))
    p_sole = ca.mtimes(world_swing.R, ca.DM(sole.translation)) + world_swing.p
    v_body, w_body = res.velocity[swing]
    v_sole = ca.mtimes(world_swing.R, v_body + ca.cross(w_body, ca.DM(sole.translation)))
    w_sole = ca.mtimes(world_swing.R, w_body)

    swing_foot = "left" if support == "right" else "right"
    c_support = ca.DM(cylinder_centre(robot, support))
    c_swing = ca.mtimes(r_sole, ca.DM(cylinder_centre(robot, swing_foot))) + p_sole
    gap = c_swing[:2] - c_support[:2]
    distance = ca.sqrt(gap[0] ** 2 + gap[1] ** 2) - 2 * robot.collision_radius

    def mass_com(name, mass, c):
        return inertial[name][:2] if name in inertial else (mass, ca.DM(c))

    root = tree.world_from_root
    m_root, c_root = mass_com(tree.root_name, tree.root_mass, tree.root_com)
    total = m_root
    com = m_root * (ca.mtimes(ca.DM(root.rotation), c_root) + ca.DM(root.translation))
    for i, body in enumerate(tree.bodies):
        m_b, c_b = mass_com(body.name, body.mass, body.com)
        com += m_b * (ca.mtimes(res.world[i].R, c_b) + res.world[i].p)
        total += m_b
    return {
        "swing_position": p_sole,
        "swing_rotation": ca.reshape(r_sole.T, 9, 1),
        "swing_velocity": v_sole,
        "swing_angular_velocity": w_sole,
        "collision_distance": distance,
        "com": com / total,
    }


def build_model(robot: Robot, support: str = "right", uncertain: bool = False) -> SymbolicModel:
    """Build the SX model of `robot` standing on its `support` foot ("right" or "left"). With `uncertain`,
    every body's mass and CoM are parameters θ (`inertial_parameters`), a fourth input of `pointwise`."""
    tree = support_tree(robot, support)
    n = len(robot.leg_joints)
    q, dq, ddq = ca.SX.sym("q", n), ca.SX.sym("dq", n), ca.SX.sym("ddq", n)
    theta, theta_names, inertial = inertial_parameters(tree) if uncertain else (None, (), {})
    res = rnea(tree, q, dq, ddq, inertial)
    tau = ca.vertcat(*res.tau)
    force, moment = res.root_force, res.root_moment
    fz = force[2]
    zmp = ca.vertcat(-moment[1] / fz, moment[0] / fz)
    friction = force[0] ** 2 + force[1] ** 2 - robot.mu**2 * fz**2

    kin = swing_kinematics(robot, tree, res, support, inertial)
    power = ca.sum1(robot.motor_coefficient * tau**2 + tau * dq)
    outputs = {
        "tau": tau,
        "wrench": ca.vertcat(force, moment),
        "zmp": zmp,
        "friction": friction,
        "fz": fz,
        **kin,
        "power": power,
    }
    inputs, names = [q, dq, ddq], ["q", "dq", "ddq"]
    if uncertain:
        inputs, names = inputs + [theta], names + ["theta"]
    pointwise = ca.Function("pointwise", inputs, [outputs[k] for k in QUANTITIES], names, list(QUANTITIES))
    return SymbolicModel(
        robot=robot,
        support=support,
        tree=tree,
        q=q,
        dq=dq,
        ddq=ddq,
        outputs=outputs,
        pointwise=pointwise,
        theta=theta,
        theta_names=theta_names,
    )
