"""One NLP solve with IPOPT (CasADi `nlpsol`), the functions supplied as Python callbacks with exact
first derivatives (our chain rule over compiled model Jacobians); the exact Hessian of the Lagrangian
when the caller gives one (every planner does), else L-BFGS. The callbacks use CasADi's copy-free
buffer interface: converting a DM of ~10⁶ Jacobian entries cost ~60 ms per evaluation.

Failure is reported, never returned as a result: an infeasible problem raises `InfeasibleTask`,
any other unsuccessful return (iteration limit, evaluation error, restoration failure) `SolverFailed`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import casadi as ca
import numpy as np

from safemotion.errors import InfeasibleTask, SolverFailed
from safemotion.plan.blas import single_threaded

SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
PREDICTED_MAX_ITER = 100  # from an SQP step (warm rounds take 2–45 iterations)
INFEASIBLE = ("Infeasible_Problem_Detected", "Restoration_Failed", "Not_Enough_Degrees_Of_Freedom")

# x → (value (m,), jacobian (m, n) or None)
Rows = Callable[[np.ndarray, bool], tuple[np.ndarray, np.ndarray | None]]


@dataclass
class NLPResult:
    x: np.ndarray
    cost: float
    status: str
    iterations: int
    seconds: float  # wall time of the solve
    evaluation_seconds: float  # of which in our function and derivative evaluations
    evaluations: int
    lam_g: np.ndarray | None = None  # multipliers, for a warm start of the next solve
    lam_x: np.ndarray | None = None
    rows: int = 0


class _Timed:
    """Shared evaluation cache and clock of one solve."""

    def __init__(self, rows: Rows):
        self.rows, self.seconds, self.calls = rows, 0.0, 0
        self._key, self._value, self._jac = None, None, None

    def get(self, x: np.ndarray, gradient: bool):
        key = x.tobytes()
        if key != self._key or (gradient and self._jac is None):
            start = time.perf_counter()
            value, jac = self.rows(x, gradient)
            if not np.all(np.isfinite(value)) or (jac is not None and not np.all(np.isfinite(jac))):
                raise FloatingPointError("model evaluation produced NaN or inf")
            self.seconds += time.perf_counter() - start
            self.calls += 1
            self._key, self._value, self._jac = key, value, jac
        return self._value, self._jac


def _sparsity(pattern: np.ndarray | None, shape: tuple[int, int]) -> ca.Sparsity:
    """CasADi sparsity of an (m, n) bool pattern (dense when None)."""
    if pattern is None:
        return ca.Sparsity.dense(*shape)
    col, row = np.nonzero(pattern.T)  # column-major order of the nonzeros
    return ca.Sparsity.triplet(*shape, row.tolist(), col.tolist())


class _Jacobian(ca.Callback):
    """The constraints' Jacobian, dense or with a declared sparsity `pattern` (m, n) bool."""

    def __init__(
        self,
        name,
        timed: _Timed,
        n_x: int,
        n_out: int,
        opts,
        pattern: np.ndarray | None,
        sparsity: ca.Sparsity,
    ):
        ca.Callback.__init__(self)
        self.timed, self.n_x, self.n_out, self.sparsity = timed, n_x, n_out, sparsity
        self.pattern_t = None if pattern is None else pattern.T
        self.construct(name, opts)

    def get_n_in(self):
        return 2

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self.n_x, 1) if i == 0 else ca.Sparsity(self.n_out, 1)

    def get_sparsity_out(self, i):
        return self.sparsity

    def has_eval_buffer(self):
        return True

    def eval_buffer(self, arg, res):  # copy-free: writes the column-major nonzeros in place
        jac = self.timed.get(np.frombuffer(arg[0], dtype=np.float64).copy(), True)[1]
        out = np.frombuffer(res[0], dtype=np.float64)
        out[:] = jac.ravel(order="F") if self.pattern_t is None else jac.T[self.pattern_t]
        return 0


class _Function(ca.Callback):
    def __init__(self, name, rows: Rows, n_x: int, n_out: int, pattern: np.ndarray | None = None):
        ca.Callback.__init__(self)
        self.timed, self.n_x, self.n_out, self.pattern = _Timed(rows), n_x, n_out, pattern
        self.sparsity = _sparsity(pattern, (n_out, n_x))
        self._jacobian = None
        self.construct(name, {})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self.n_x, 1)

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(self.n_out, 1)

    def has_eval_buffer(self):
        return True

    def eval_buffer(self, arg, res):
        x = np.frombuffer(arg[0], dtype=np.float64).copy()
        np.frombuffer(res[0], dtype=np.float64)[:] = self.timed.get(x, False)[0]
        return 0

    def has_jacobian(self):
        return True

    def has_jac_sparsity(self, oind, iind):
        return self.pattern is not None

    def get_jac_sparsity(self, oind, iind, symmetric):
        return self.sparsity

    def get_jacobian(self, name, inames, onames, opts):
        self._jacobian = _Jacobian(name, self.timed, self.n_x, self.n_out, opts, self.pattern, self.sparsity)
        return self._jacobian


class _Hessian(ca.Callback):
    """(x, p, σ, λ) → upper triangle of ∇²(σ f + λᵀ g), the form CasADi's IPOPT interface asks for."""

    def __init__(self, hessian: Hessian, n_x: int, n_g: int):
        ca.Callback.__init__(self)
        self.hessian, self.n_x, self.n_g, self.seconds = hessian, n_x, n_g, 0.0
        col, row = np.tril_indices(n_x)
        self._upper = (row, col)  # (row ≤ col) ordered by column, then row
        self.construct("hessian", {})

    def get_n_in(self):
        return 4

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return [
            ca.Sparsity.dense(self.n_x, 1),
            ca.Sparsity.dense(0, 1),
            ca.Sparsity.dense(1, 1),
            ca.Sparsity.dense(self.n_g, 1),
        ][i]

    def get_sparsity_out(self, i):
        return ca.Sparsity.upper(self.n_x)

    def has_eval_buffer(self):
        return True

    def eval_buffer(self, arg, res):
        start = time.perf_counter()
        x, sigma, lam = (np.frombuffer(arg[i], dtype=np.float64).copy() for i in (0, 2, 3))
        h = self.hessian(x, float(sigma[0]), lam)
        np.frombuffer(res[0], dtype=np.float64)[:] = h[self._upper]  # upper triangle, column-major
        self.seconds += time.perf_counter() - start
        return 0


# (x, σ, λ) → ∇²(σ f + λᵀ g), (n, n)
Hessian = Callable[[np.ndarray, float, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class _Problem:
    """What one solve passes unchanged to IPOPT however it starts (from a predicted point or from x0): the
    functions, the bounds on x and on the constraints' rows, the tolerance and the caller's options."""

    cost: Rows
    constraints: Rows
    n_constraints: int
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    tol: float
    warm: bool
    hessian: Hessian | None
    options: dict | None
    pattern: np.ndarray | None


def solve(
    cost: Rows,
    constraints: Rows,
    n_constraints: int,
    x0: np.ndarray,
    lbx: np.ndarray,
    ubx: np.ndarray,
    lbg: np.ndarray,
    ubg: np.ndarray,
    max_iter: int = 500,
    tol: float = 1e-7,
    warm: bool = False,
    hessian: Hessian | None = None,
    options: dict | None = None,
    lam_g0: np.ndarray | None = None,
    lam_x0: np.ndarray | None = None,
    pattern: np.ndarray | None = None,
    predict: bool = False,
) -> NLPResult:
    """Minimise cost(x) s.t. lbg ≤ constraints(x) ≤ ubg, lbx ≤ x ≤ ubx, from x0 (exact Hessian of the
    Lagrangian when `hessian` is given, else L-BFGS). `pattern` (m, n) bool: the constraints' Jacobian
    sparsity (entries outside it are not passed on; the caller guarantees they are zero). `predict` (with a
    Hessian and multipliers `lam_g0`): IPOPT starts from `sqp_step`'s point and multipliers, and if it does
    not finish from there in PREDICTED_MAX_ITER iterations, from x0 (the iterations of both are counted).
    BLAS runs on one thread meanwhile (`blas.single_threaded`)."""
    start, wasted = time.perf_counter(), 0
    x0 = np.clip(x0, lbx, ubx)
    problem = _Problem(
        cost, constraints, n_constraints, lbx, ubx, lbg, ubg, tol, warm, hessian, options, pattern
    )
    with single_threaded():  # BLAS threads only spin on problems this small (`blas`)
        if predict and hessian is not None and lam_g0 is not None:
            result, wasted = _solve_from_sqp_step(problem, x0, lam_g0, lam_x0, max_iter, start)
            if result is not None:
                return result
        return _ipopt(problem, x0, lam_g0, lam_x0, max_iter, start, wasted)


def _solve_from_sqp_step(
    problem: _Problem,
    x0: np.ndarray,
    lam_g0: np.ndarray,
    lam_x0: np.ndarray | None,
    max_iter: int,
    start: float,
) -> tuple[NLPResult | None, int]:
    """IPOPT from `sqp_step`'s point and row multipliers (the bounds' `lam_x0` as given), at most
    PREDICTED_MAX_ITER iterations: (its result, 0), its `seconds` counted from `start` (s, `perf_counter`:
    the SQP step's time counts as the solver's); (None, 0) when the QP fails; (None, the iterations spent)
    when IPOPT does (the caller then solves from x0)."""
    p = problem
    step = sqp_step(p.cost, p.constraints, p.hessian, x0, lam_g0, p.lbx, p.ubx, p.lbg, p.ubg)
    if step is None:
        return None, 0
    # its point and row multipliers; the bounds' from before (the QP's too: one atlas kick crept, steps cut
    # to 4·10⁻³, for 500 iterations; with these, 10)
    try:
        step_start = time.perf_counter()
        x = np.clip(step[0], p.lbx, p.ubx)
        result = _ipopt(p, x, step[1], lam_x0, min(max_iter, PREDICTED_MAX_ITER), step_start, 0)
        result.seconds = time.perf_counter() - start  # the SQP step's time counts as the solver's
        return result, 0
    except (SolverFailed, InfeasibleTask) as exc:  # then from the start point as given
        return None, exc.iterations or 0


def _ipopt(
    problem: _Problem,
    x0: np.ndarray,
    lam_g0: np.ndarray | None,
    lam_x0: np.ndarray | None,
    max_iter: int,
    start: float,
    wasted: int,
) -> NLPResult:
    """One IPOPT run from x0 (within the bounds), primal-dual warm started when `lam_g0` is given; its
    `seconds` counted from `start` (s, `perf_counter`), `wasted` iterations (of an earlier attempt) added to
    its own."""
    p, n_x = problem, x0.size
    f_cb = _Function("cost", lambda x, grad: _scalar(p.cost, x, grad), n_x, 1)
    g_cb = _Function("constraints", p.constraints, n_x, p.n_constraints, p.pattern)
    x = ca.MX.sym("X", n_x)
    opts = _ipopt_options(p.hessian is None, max_iter, p.tol, p.warm, lam_g0 is not None, p.options)
    h_cb = None
    if p.hessian is not None:
        h_cb = _Hessian(p.hessian, n_x, p.n_constraints)
        opts["hess_lag"] = h_cb
    solver = ca.nlpsol("plan", "ipopt", {"x": x, "f": f_cb(x), "g": g_cb(x)}, opts)
    try:
        warm_args = {} if lam_g0 is None else {"lam_g0": lam_g0, "lam_x0": lam_x0}
        sol = solver(x0=x0, lbx=p.lbx, ubx=p.ubx, lbg=p.lbg, ubg=p.ubg, **warm_args)
    except RuntimeError as exc:
        raise SolverFailed(f"IPOPT stopped on an evaluation error: {exc}") from exc
    seconds = time.perf_counter() - start
    status, iterations = _checked_status(solver.stats(), sol, max_iter, seconds)
    evaluation_seconds = f_cb.timed.seconds + g_cb.timed.seconds + (h_cb.seconds if h_cb else 0.0)
    return NLPResult(
        x=np.asarray(sol["x"]).ravel(),
        cost=float(sol["f"]),
        status=status,
        iterations=iterations + wasted,
        seconds=seconds,
        evaluation_seconds=evaluation_seconds,
        evaluations=g_cb.timed.calls,
        lam_g=np.asarray(sol["lam_g"]).ravel(),
        lam_x=np.asarray(sol["lam_x"]).ravel(),
    )


def _ipopt_options(
    limited_memory: bool, max_iter: int, tol: float, warm: bool, primal_dual: bool, options: dict | None
) -> dict:
    """`nlpsol` options of one IPOPT solve: L-BFGS when `limited_memory` (no Hessian given), a smaller
    initial barrier when `warm`, a primal-dual warm start when `primal_dual` (row multipliers given), then
    the caller's IPOPT `options` (names without the `ipopt.` prefix) over these."""
    opts = {
        "ipopt.hessian_approximation": "limited-memory" if limited_memory else "exact",
        "ipopt.max_iter": int(max_iter),
        "ipopt.tol": tol,
        "ipopt.constr_viol_tol": 1e-8,
        "ipopt.acceptable_tol": 1e-5,
        "ipopt.acceptable_constr_viol_tol": 1e-7,
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "print_time": False,
        "ipopt.bound_relax_factor": 0.0,
        "ipopt.mu_strategy": "adaptive",
    }  # measured: ~half the iterations of "monotone" on our grids
    if warm:
        opts["ipopt.mu_init"] = 1e-4
    if primal_dual:  # primal-dual warm start from a neighbouring problem's solution
        opts.update(
            {
                "ipopt.warm_start_init_point": "yes",
                "ipopt.mu_init": 1e-6,
                "ipopt.warm_start_bound_push": 1e-9,
                "ipopt.warm_start_slack_bound_push": 1e-9,
                "ipopt.warm_start_mult_bound_push": 1e-9,
                # next to an optimum with more active rows than variables (the minimum-time step: 64 and
                # 2 bounds for 61), a permanent δ_c on the constraint block: measured 26 → 22 iterations
                # and a third of IPOPT's time on a step 1 cm longer (fewer inertia corrections); from a
                # first guess HOAP-3 gains nothing, G1 and Talos do (the exchange's round 1: COLD_START)
                "ipopt.perturb_always_cd": "yes",
            }
        )
    opts.update({f"ipopt.{k}": v for k, v in (options or {}).items()})
    return opts


def _checked_status(stats: dict, sol: dict, max_iter: int, seconds: float) -> tuple[str, int]:
    """(IPOPT's return status, its iteration count) of a successful solve; raises `InfeasibleTask` when
    IPOPT found the constraints infeasible, `SolverFailed` (with its last point `sol["x"]` and the solve's
    wall time `seconds`, s) on any other unsuccessful return."""
    status = str(stats.get("return_status"))
    iterations = int(stats.get("iter_count", -1))
    if status in INFEASIBLE:
        raise InfeasibleTask(
            f"IPOPT: {status} after {iterations} iterations — the task's constraints cannot "
            "all be met (check step length, limits, margins)",
            iterations=iterations,
        )
    if status not in SUCCESS:
        raise SolverFailed(
            f"IPOPT: {status} after {iterations} iterations (max_iter={max_iter})",
            x=np.asarray(sol["x"]).ravel(),
            iterations=iterations,
            seconds=seconds,
        )
    return status, iterations


def sqp_step(
    cost: Rows,
    constraints: Rows,
    hessian: Hessian,
    x: np.ndarray,
    lam_g: np.ndarray,
    lbx: np.ndarray,
    ubx: np.ndarray,
    lbg: np.ndarray,
    ubg: np.ndarray,
    near: float = 0.1,
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """One step of sequential quadratic programming from (x, λ): min ½dᵀHd + ∇fᵀd over the rows linearised
    at x, lbg ≤ g + Jd ≤ ubg and lbx ≤ x + d ≤ ubx; H = ∇²L(x, λ) with its eigenvalues floored at 10⁻⁶ of the
    largest (a convex QP), only the rows within `near` of a bound (one step of a nearby task does not reach
    the others: the same step as with every row, the QP 157 → 47 ms for 659 → 151 rows), solved by ProxQP
    (qpOASES is as fast but prints its licence at every construction, casadi#3522). (x + d, the QP's
    multipliers for every row (0 off the near ones), for the bounds), or None if the QP fails. A start for
    IPOPT on a task next to a solved one: from the old optimum, pinned at its active constraints and 1 cm off
    the new end pose, IPOPT crept (steps cut to 10⁻³) into its restoration phase: 58 iterations in the first
    round of a step 1 cm longer, 26 from this point; adding two instants to an optimum: 17 → 8."""
    g, jac = constraints(x, True)
    _, grad = cost(x, True)
    h = hessian(x, 1.0, lam_g)
    w, v = np.linalg.eigh((h + h.T) / 2)
    h = (v * np.maximum(w, 1e-6 * max(1.0, float(np.abs(w).max())))) @ v.T
    rows = np.flatnonzero((g > ubg - near) | (g < lbg + near))
    big = 1e20  # a finite infinity for the QP solver (qpOASES took ~30 % longer with np.inf)
    qp = ca.conic(
        "sqp_step",
        "proxqp",
        {"h": ca.Sparsity.dense(x.size, x.size), "a": ca.Sparsity.dense(rows.size, x.size)},
        {"proxqp": {"eps_abs": 1e-9}, "error_on_fail": False},
    )
    sol = qp(
        h=h,
        g=grad,
        a=jac[rows],
        lba=np.maximum(lbg[rows] - g[rows], -big),
        uba=np.minimum(ubg[rows] - g[rows], big),
        lbx=lbx - x,
        ubx=ubx - x,
    )
    if not qp.stats().get("success", False):
        return None
    lam = np.zeros(g.size)
    lam[rows] = np.asarray(sol["lam_a"]).ravel()
    return np.clip(x + np.asarray(sol["x"]).ravel(), lbx, ubx), lam, np.asarray(sol["lam_x"]).ravel()


def _scalar(cost: Rows, x: np.ndarray, gradient: bool):
    value, grad = cost(x, gradient)
    return np.array([value]), (None if grad is None else grad[None, :])
