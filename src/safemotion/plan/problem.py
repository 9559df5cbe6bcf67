"""Numeric workspace of one (robot, task): constraint rows and their exact X-derivatives at any instants.

Every instant-wise quantity is a compiled function of the state (q, q̇, q̈) with its Jacobian; the
state at normalised time τ = t/T is linear in the coefficients P (q = P·B(τ), q̇ = P·B'(τ)/T,
q̈ = P·B''(τ)/T²), so the derivatives w.r.t. X = (P row-major, T) follow by the chain rule in NumPy,
vectorised over all instants. Instants are fixed in τ: a grid stretches with T.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from functools import cached_property

import casadi as ca
import numpy as np

from safemotion.certify.certificate import Certifier
from safemotion.certify.constraints import ConstraintInfo, constraint_expressions
from safemotion.errors import InvalidInput
from safemotion.model.compiled import compiled
from safemotion.model.double_support import model_for
from safemotion.model.quantities import SymbolicModel
from safemotion.robot.load import Robot
from safemotion.tasks.task import Task
from safemotion.trajectory.bspline import SplineBasis
from safemotion.trajectory.motion import Motion


def _state_functions(
    name: str, model: SymbolicModel, rows: ca.SX, native: bool
) -> tuple[ca.Function, ca.Function]:
    """(q, q̇, q̈, window) → (rows, d rows/ds) and (q, q̇, q̈, window, w) → d²(wᵀ rows)/ds², s = (q, q̇, q̈);
    compiled. `window` is the swing window w(τ), a known function of the instant (not of X). (The rows
    alone: `StateRows.values_function`, compiled when first needed.)"""
    state = ca.vertcat(model.q, model.dq, model.ddq)
    w = ca.SX.sym("w", rows.shape[0])
    f = ca.Function(name, [model.q, model.dq, model.ddq, model.window], [rows, ca.jacobian(rows, state)])
    h = ca.Function(
        f"{name}_hessian",
        [model.q, model.dq, model.ddq, model.window, w],
        [ca.densify(ca.hessian(ca.dot(w, rows), state)[0])],
    )
    return (compiled(f), compiled(h)) if native else (f, h)


def _condition_name(model: SymbolicModel, quantity: ca.SX) -> str:
    """A name for a condition's compiled functions from its expression: the same quantity (both ends' swing
    pose, the three clearances) is compiled once, for every task that has it."""
    f = ca.Function("quantity", [model.q, model.dq, model.ddq, model.window], [quantity])
    return f"condition_{hashlib.sha256(f.serialize().encode()).hexdigest()[:12]}"


class _Numeric:
    """A CasADi function called on NumPy arrays through its copy-free buffer interface, dense outputs
    (converting DM results to NumPy element by element cost more than evaluating them)."""

    def __init__(self, f: ca.Function):
        self.buffer, self.run = f.buffer()
        self.shapes = [f.sparsity_out(i).shape for i in range(f.n_out())]
        self.nonzeros = [
            np.array(f.sparsity_out(i).row()) + shape[0] * np.array(f.sparsity_out(i).get_col())
            for i, shape in enumerate(self.shapes)
        ]  # column-major flat index of each nonzero
        self.results = [np.zeros(flat.size) for flat in self.nonzeros]
        for i, r in enumerate(self.results):
            self.buffer.set_res(i, memoryview(r))
        self.dense_in = all(f.sparsity_in(i).is_dense() for i in range(f.n_in()))

    def __call__(self, *args: np.ndarray, outputs: int | None = None) -> list[np.ndarray]:
        """The dense outputs (only the first `outputs` of them: a scatter into a dense Jacobian costs
        twice the evaluation)."""
        if not self.dense_in:
            raise ValueError("buffered calls need dense inputs")
        inputs = [np.asarray(a, dtype=np.float64).ravel(order="F") for a in args]  # column-major nonzeros
        for i, a in enumerate(inputs):
            self.buffer.set_arg(i, memoryview(a))
        self.run()
        out = []
        for shape, flat, r in list(zip(self.shapes, self.nonzeros, self.results))[:outputs]:
            dense = np.zeros(shape[0] * shape[1])
            dense[flat] = r
            out.append(dense.reshape(shape, order="F"))
        return out


@dataclass
class StateRows:
    """Rows r(q, q̇, q̈) of one kind, evaluated with their X-gradients at arrays of τ."""

    function: ca.Function
    hessian_function: ca.Function
    n_rows: int
    basis: SplineBasis
    model: SymbolicModel = field(repr=False, default=None)  # for the window input w(τ) and the constants
    _maps: dict = field(default_factory=dict, repr=False)
    rows: ca.SX | None = field(repr=False, default=None)
    native: bool = False
    # (key of the last X, τ evaluated with Jacobians, results)
    _last: tuple | None = field(default=None, repr=False)

    @staticmethod
    def build(name: str, model: SymbolicModel, rows: ca.SX, basis: SplineBasis, native: bool) -> "StateRows":
        f, h = _state_functions(name, model, rows, native)
        return StateRows(f, h, rows.shape[0], basis, model, rows=rows, native=native)

    @cached_property
    def values_function(self) -> ca.Function:
        """(q, q̇, q̈, window) → rows, without their Jacobian (a third of the work: the optimiser's value
        calls, the guaranteed planner's polishing); compiled on first use (cached on disk)."""
        m = self.model
        f = ca.Function(f"{self.function.name()}_values", [m.q, m.dq, m.ddq, m.window], [self.rows])
        return compiled(f) if self.native else f

    def _states(self, x: np.ndarray, tau: np.ndarray):
        ns = self.basis.n_coefficients
        p = x[:-1].reshape(-1, ns)
        duration = x[-1]
        b = [self.basis.matrix(tau, d) for d in range(3)]
        window = self.model.window_values(self.basis, tau, b[0])
        return p, duration, b, (p @ b[0].T, p @ b[1].T / duration, p @ b[2].T / duration**2, window)

    def _evaluated(self, x: np.ndarray, tau: np.ndarray):
        """(p, T, B-spline matrices, state, rows (R, N), d rows/ds (R, N, 3·n_j)) at X, τ; the last one kept
        (the optimiser asks for the Jacobian and then the Hessian at the same point)."""
        key = (x.tobytes(), tau.tobytes())
        if self._last is None or self._last[0] != key:
            p, duration, b, state = self._states(x, tau)
            values, jac = self._map(self.function, tau.size)(*state)
            self._last = (key, (p, duration, b, state, values, jac.reshape(self.n_rows, tau.size, -1)))
        return self._last[1]

    def _map(self, f: ca.Function, n: int) -> _Numeric:
        key = (f.name(), n)
        if key not in self._maps:
            self._maps[key] = _Numeric(f.map(n))
        return self._maps[key]

    def pattern(self, tau: np.ndarray) -> np.ndarray:
        """(N, R, n_x) bool: which X_j each row can depend on at each τ — the rows' structural
        dependence on (q, q̇, q̈) of each joint times the B-spline support (cubic: 4 spans)."""
        nj, ns = self.function.size1_in(0), self.basis.n_coefficients
        sp = self.function.sparsity_out(1)
        dep = np.zeros(sp.shape, bool)
        dep[np.array(sp.row()), np.array(sp.get_col())] = True
        support = [self.basis.matrix(tau, d) != 0 for d in range(3)]  # (N, ns) each
        out = np.zeros((len(tau), self.n_rows, nj, ns), bool)
        for d in range(3):
            out |= dep[None, :, d * nj : (d + 1) * nj, None] & support[d][:, None, None, :]
        t_dep = np.broadcast_to(dep[:, nj:].any(axis=1), (len(tau), self.n_rows))
        return np.concatenate([out.reshape(len(tau), self.n_rows, nj * ns), t_dep[:, :, None]], axis=2)

    def hessian(self, x: np.ndarray, tau: np.ndarray, weights: np.ndarray) -> np.ndarray:
        """∇²_X Σ_k Σ_r weights[k, r] · row_r(state at τ_k) — (n_x, n_x), exact. Instants whose
        weights are all zero are skipped."""
        tau = np.asarray(tau, float)
        keep = np.any(weights != 0, axis=1)
        if not np.any(keep):
            return np.zeros((x.size, x.size))
        p, duration, (b0, b1, b2), (q, dq, ddq, window), _, jac = self._evaluated(x, tau)
        weights, b0, b1, b2 = weights[keep], b0[keep], b1[keep], b2[keep]
        q, dq, ddq, window = q[:, keep], dq[:, keep], ddq[:, keep], window[:, keep]
        n = weights.shape[0]
        nj, ns = p.shape
        n_x = nj * ns + 1
        gamma = np.einsum("rn,rns->ns", weights.T, jac[:, keep])  # dφ/ds per instant, φ = Σ_r w_r row_r
        hs = self._map(self.hessian_function, n)(q, dq, ddq, window, weights.T)[0]
        hs = hs.reshape(3 * nj, n, 3 * nj).transpose(1, 0, 2)  # (N, 36, 36)
        # X → s = (q, q̇, q̈) at τ_k: d s_dj / dP_ji = B_d(τ_k)_i / T^d (joint j's coefficients only) and
        # d s_dj / dT = c_dj; Σ_k J_kᵀ H_k J_k by blocks, without dense Jacobians (and without BLAS: its
        # threads spin against IPOPT's linear solver on small machines)
        a = np.stack([b0, b1 / duration, b2 / duration**2], axis=1)  # (N, 3, Ns)
        c = np.stack([np.zeros_like(dq.T), -dq.T / duration, -2 * ddq.T / duration], axis=1)  # (N, 3, nj)
        hs = hs.reshape(n, 3, nj, 3, nj)
        h_pp = np.einsum("ndi,ndjkl->jikl", a, np.einsum("ndjek,nel->ndjkl", hs, a))
        u = np.einsum("ndjek,nek->ndj", hs, c)
        out = np.zeros((n_x, n_x))
        out[:-1, :-1] = h_pp.reshape(nj * ns, nj * ns)
        out[:-1, -1] = out[-1, :-1] = np.einsum("ndi,ndj->ji", a, u).ravel()
        out[-1, -1] = np.einsum("ndj,ndj->", c, u)
        g_d, g_a = gamma[:, nj : 2 * nj], gamma[:, 2 * nj :]  # (N, nj)
        cross = -(g_d.T @ b1 / duration**2 + 2 * (g_a.T @ b2) / duration**3).ravel()
        out[:-1, -1] += cross
        out[-1, :-1] += cross
        out[-1, -1] += float(np.sum(2 * g_d * dq.T) / duration**2 + np.sum(6 * g_a * ddq.T) / duration**2)
        return out

    def pair_gradients(self, x: np.ndarray, tau: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """dX of row rows[c] at τ[c] for each pair c: (C, n_x) (the guaranteed planner needs a few rows at
        each of many instants, not every row)."""
        unique, index = np.unique(np.asarray(tau, float), return_inverse=True)
        return self.at_pairs(x, unique, index.ravel(), np.asarray(rows, int))[1]

    def at_pairs(self, x: np.ndarray, tau: np.ndarray, instants: np.ndarray, rows: np.ndarray):
        """Values (C,) and dX (C, n_x) of row rows[c] at τ[instants[c]]: the chain rule for those pairs only
        (it costs more than the model: the exchange method asks for one row at most of its instants)."""
        evaluated = self._evaluated(x, np.asarray(tau, float))
        p, duration, (b0, b1, b2), (q, dq, ddq, window), values, jac = evaluated
        nj = p.shape[0]
        jac = jac[rows, instants]  # (C, 3·n_j)
        jq, jdq, jddq = jac[:, :nj], jac[:, nj : 2 * nj], jac[:, 2 * nj :]
        d_p = (
            jq[:, :, None] * b0[instants][:, None, :]
            + jdq[:, :, None] * b1[instants][:, None, :] / duration
            + jddq[:, :, None] * b2[instants][:, None, :] / duration**2
        ).reshape(rows.size, -1)
        d_t = -(np.sum(jdq * dq.T[instants], axis=1) + 2 * np.sum(jddq * ddq.T[instants], axis=1)) / duration
        return values[rows, instants], np.concatenate([d_p, d_t[:, None]], axis=1)

    def __call__(self, x: np.ndarray, tau: np.ndarray, gradient: bool = True):
        """values (N, R) and, with `gradient`, dX (N, R, n_x) at τ (N,) for parameters X."""
        tau = np.asarray(tau, float)
        n = tau.size
        if not gradient:
            state = self._states(x, tau)[3]
            if self.rows is None:
                return self._map(self.function, n)(*state, outputs=1)[0].T, None
            return self._map(self.values_function, n)(*state)[0].T, None
        p, duration, (b0, b1, b2), (q, dq, ddq, window), values, jac = self._evaluated(x, tau)
        values = values.T  # (N, R)
        nj, ns = p.shape
        jac = jac.transpose(1, 0, 2)  # (N, R, 36)
        jq, jdq, jddq = jac[:, :, :nj], jac[:, :, nj : 2 * nj], jac[:, :, 2 * nj :]
        d_p = (
            np.einsum("nrj,ni->nrji", jq, b0)
            + np.einsum("nrj,ni->nrji", jdq, b1) / duration
            + np.einsum("nrj,ni->nrji", jddq, b2) / duration**2
        ).reshape(n, self.n_rows, nj * ns)
        d_t = -(np.einsum("nrj,jn->nr", jdq, dq) + 2 * np.einsum("nrj,jn->nr", jddq, ddq)) / duration
        return values, np.concatenate([d_p, d_t[:, :, None]], axis=2)


@dataclass
class Problem:
    """Robot + task, ready to be discretised: continuous rows g ≤ 0, conditions, cost, bounds."""

    robot: Robot
    task: Task
    model: SymbolicModel
    basis: SplineBasis
    infos: list[ConstraintInfo]
    scales: np.ndarray
    continuous: StateRows  # the constraint rows g (≤ 0 required) — same order as the certificate
    conditions: list[StateRows]
    certifier: Certifier
    quadrature: tuple[np.ndarray, np.ndarray] = field(repr=False, default=None)  # τ nodes, weights (sum 1)
    room: np.ndarray | None = None  # (n_x,) rad kept free inside each coefficient's joint limits (box centre)
    native: bool = True

    @staticmethod
    def build(robot: Robot, task: Task, native: bool = True) -> "Problem":
        model = model_for(robot, task.support, task.n_coefficients, task.describe())
        basis = SplineBasis(task.n_coefficients, task.ends)
        values = model.values()
        g, infos = constraint_expressions(model, values, task.continuous, task.safety)
        continuous = StateRows.build("plan_constraints", model, g, basis, native)
        conditions = [
            StateRows.build(
                _condition_name(model, c.quantity(values)), model, c.quantity(values), basis, native
            )
            for c in task.conditions
        ]
        nodes, weights = np.polynomial.legendre.leggauss(8)
        u = basis.breakpoints
        tau = np.concatenate([u[k] + (nodes + 1) / 2 * (u[k + 1] - u[k]) for k in range(basis.n_spans)])
        w = np.concatenate([weights / 2 * (u[k + 1] - u[k]) for k in range(basis.n_spans)])
        certifier = Certifier.build(
            robot,
            task.support,
            task.n_coefficients,
            task.continuous,
            model=model,
            safety=task.safety,
            ends=basis.ends,
        )
        return Problem(
            robot,
            task,
            model,
            basis,
            infos,
            np.array([c.scale for c in infos]),
            continuous,
            conditions,
            certifier,
            (tau, w),
            native=native,
        )

    @cached_property
    def power(self) -> StateRows:
        """The electric power P(q, q̇, q̈) (W) with its derivatives: built (and compiled) only for an energy
        cost — its Hessian is the largest compiled function of a problem."""
        power = self.model.values()["power"]
        return StateRows.build("plan_power", self.model, power, self.basis, self.native)

    @property
    def n_x(self) -> int:
        return len(self.robot.leg_joints) * self.basis.n_coefficients + 1

    @cached_property
    def twins(self) -> tuple[np.ndarray, np.ndarray]:
        """For each continuous row, the row that is its mirror image (g_twin = −g − width·scale: the two
        sides of one bound, e.g. dq_max[j] / dq_min[j], width = 2·limit/scale), or −1; and that width.
        Checked numerically on the problem's rows."""
        names = [c.name for c in self.infos]
        twin = np.full(len(names), -1)
        for i, c in enumerate(self.infos):
            if c.kind in ("dq", "tau") and "_max[" in c.name and c.name.replace("_max[", "_min[") in names:
                twin[i] = names.index(c.name.replace("_max[", "_min["))
        i = np.flatnonzero(twin >= 0)
        rng = np.random.default_rng(0)
        x = self.initial_guess() + np.r_[rng.normal(scale=0.1, size=self.n_x - 1), 0.0]
        g, _ = self.continuous(x, rng.uniform(size=5), False)
        width = np.zeros(len(names))
        width[i] = -(g[0, i] + g[0, twin[i]]) / self.scales[i]
        if not np.allclose(
            g[:, i] + g[:, twin[i]] + width[i] * self.scales[i], 0.0, atol=1e-9 * self.scales[i].max()
        ):
            raise AssertionError("rows named as the two sides of one bound are not mirror images")
        return twin, width

    def cost(self, x: np.ndarray, gradient: bool = True):
        """(cost, dcost/dX): T (s) or electric energy (J)."""
        if self.task.cost == "duration":
            grad = np.zeros(self.n_x)
            grad[-1] = 1.0
            return float(x[-1]), grad
        tau, w = self.quadrature
        p, dp = self.power(x, tau, gradient)
        duration = x[-1]
        energy = duration * float(w @ p[:, 0])
        if not gradient:
            return energy, None
        grad = duration * np.einsum("n,nx->x", w, dp[:, 0, :])
        grad[-1] += energy / duration
        return energy, grad

    def cost_hessian(self, x: np.ndarray) -> np.ndarray:
        """∇²_X of the cost: 0 for T; for E = T·Σ w_k P(τ_k): T ∇²S + e_T ∇Sᵀ + ∇S e_Tᵀ."""
        if self.task.cost == "duration":
            return np.zeros((self.n_x, self.n_x))
        tau, w = self.quadrature
        _, dp = self.power(x, tau, True)
        grad_s = np.einsum("n,nx->x", w, dp[:, 0, :])
        out = x[-1] * self.power.hessian(x, tau, w[:, None])
        out[-1, :] += grad_s
        out[:, -1] += grad_s
        return out

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Variable bounds: joint limits on every coefficient (the convex-hull property makes them hold
        for all t, docs/DESIGN.md decision 4) and the task's duration bounds."""
        ns = self.basis.n_coefficients
        lo = np.concatenate([np.repeat(self.robot.limit_array("q_min"), ns), [self.task.duration_bounds[0]]])
        hi = np.concatenate([np.repeat(self.robot.limit_array("q_max"), ns), [self.task.duration_bounds[1]]])
        if self.room is not None:
            room = np.minimum(self.room, (hi - lo) / 2)
            lo, hi = lo + room, hi - room
        if self.task.fixed_ends is not None:  # q(0), q(T): the first and last coefficient of every joint
            for end, column in zip(self.task.fixed_ends, (0, ns - 1)):
                idx = np.arange(len(end)) * ns + column
                if np.any(np.asarray(end) < lo[idx] - 1e-12) or np.any(np.asarray(end) > hi[idx] + 1e-12):
                    raise InvalidInput(
                        f"fixed end posture {np.round(end, 4).tolist()} rad is outside the joint limits"
                    )
                lo[idx] = hi[idx] = end
        for points, columns in (
            (self.task.start_points, (0, 1, 2)),
            (self.task.end_points, (ns - 3, ns - 2, ns - 1)),
        ):
            if points is None:  # a free end handed over (or to arrive in): its three control points
                continue
            points = np.asarray(points, float)
            idx = (np.arange(points.shape[0])[:, None] * ns + np.array(columns)[None, :]).ravel()
            lo[idx] = hi[idx] = points.ravel()  # IPOPT keeps a variable with equal bounds at that double
        return lo, hi

    def initial_guess(self) -> np.ndarray:
        n = len(self.robot.leg_joints)
        given = self.task.initial_posture
        posture = np.zeros(n) if given is None else np.asarray(given, float)
        lo, hi = self.robot.limit_array("q_min"), self.robot.limit_array("q_max")
        posture = np.clip(posture, lo, hi)
        if self.task.initial_path is not None:  # least-squares fit of the path, the ends kept exact
            path = np.asarray(self.task.initial_path, float)  # (K, n) at τ = 0 … 1
            m = self.basis.matrix(np.linspace(0.0, 1.0, len(path)))
            p = np.linalg.lstsq(m, path, rcond=None)[0].T  # (n, Ns)
            if self.task.fixed_ends is not None:
                p[:, 0], p[:, -1] = self.task.fixed_ends
                inner = path - np.outer(m[:, 0], p[:, 0]) - np.outer(m[:, -1], p[:, -1])
                p[:, 1:-1] = np.linalg.lstsq(m[:, 1:-1], inner, rcond=None)[0].T
            return np.concatenate(
                [np.clip(p, lo[:, None], hi[:, None]).ravel(), [self.task.initial_duration]]
            )
        if self.task.fixed_ends is not None:  # straight from one end to the other
            a, b = (np.asarray(e, float) for e in self.task.fixed_ends)
            s = np.linspace(0.0, 1.0, self.basis.n_coefficients)
            return np.concatenate(
                [(a[:, None] + (b - a)[:, None] * s[None, :]).ravel(), [self.task.initial_duration]]
            )
        return np.concatenate([np.repeat(posture, self.basis.n_coefficients), [self.task.initial_duration]])

    def motion(self, x: np.ndarray, **fields) -> Motion:
        return Motion.from_parameters(
            x,
            self.basis.n_coefficients,
            self.basis.ends,
            robot=self.robot.description,
            support=self.task.support,
            joints=tuple(self.robot.leg_joints),
            fixed_joints=dict(self.robot.fixed_joints),
            task=self.task.describe(),
            **fields,
        )
