"""The four discretisations of the continuous constraints (SPEC §4), one call each:

- `grid(problem, N)`: g(X, t_k) ≤ 0 at N instants (thesis §4.3.2); the result is then certified,
  which proves (or rules out) violations between the grid points;
- `guaranteed(problem, K)`: rigorous interval suprema of g over K intervals handed to the optimiser,
  with the gradient of g at the maximiser (thesis §4.5, eq. 4.21);
- `hybrid(problem, N)`: grid optimisation, interval verification, g(X, t_k) ≤ −v_k with
  v_k += max(Sup over [t_{k−1}, t_k], Sup over [t_k, t_{k+1}], 0), until certified (§4.7, eqs 4.22–4.23);
- `exchange(problem, N)` (ours): grid optimisation, interval verification, and every maximiser
  instant where a bound exceeds the limit or the margin is thinner than half the planning margin is
  added to the constraint instants (nothing is over-tightened); until certified.

Every method plans against limits shrunk by `margin` (a fraction of each constraint's range, or a
`RowMargins` per row and instant) and certifies against the true limits (DESIGN decision 5). Each returns a
`PlanResult`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from safemotion.certify.certificate import Certificate
from safemotion.errors import InvalidInput
from safemotion.plan import nlp
from safemotion.plan.problem import Problem
from safemotion.trajectory.motion import Motion

DEFAULT_MARGIN = 1e-3  # plan 0.1 % of each constraint's range inside its limit
METHODS = ("grid", "guaranteed", "hybrid", "exchange")
Progress = Callable[[str], None]


@dataclass
class PlanResult:
    method: str
    motion: Motion  # with its certificate, cost and solver record
    certificate: Certificate
    cost: float
    iterations: int  # IPOPT iterations, all rounds
    n_constraints: int  # rows handed to the optimiser in the last round (conditions + continuous)
    seconds: dict[str, float]  # solver, evaluations, certification, total (wall, s)
    rounds: list[dict] = field(default_factory=list)

    @property
    def certified(self) -> bool:
        return self.certificate.certified


def _quiet(_: str) -> None:
    pass


@dataclass(frozen=True)
class RowMargins:
    """A margin per constraint row and instant: `base` plus `extra` (fractions of each range), tabulated
    on instants `tau` (T, R) and interpolated linearly — e.g. room for a parameter box, the first-order
    change of each row over the box (`replan.box.box_margins`)."""

    base: float
    tau: np.ndarray  # (T,) increasing, from 0 to 1
    extra: np.ndarray  # (T, R) ≥ 0

    def __post_init__(self):
        _check_margin(self.base)
        shaped = self.tau.ndim == 1 and self.extra.ndim == 2 and self.extra.shape[:1] == self.tau.shape
        if not shaped or not np.all(np.isfinite(self.extra)) or np.any(self.extra < 0) \
                or np.any(self.base + self.extra >= 0.5):
            raise InvalidInput("row margins must be finite fractions in [0, 0.5) tabulated on increasing τ")

    def __call__(self, tau: np.ndarray) -> np.ndarray:
        tau = np.atleast_1d(np.asarray(tau, float))
        cols = [np.interp(tau, self.tau, self.extra[:, r]) for r in range(self.extra.shape[1])]
        return self.base + np.stack(cols, axis=1)

    def describe(self) -> dict:
        return {"base": self.base, "extra_max": float(self.extra.max()), "kind": "per row and instant"}


Margin = float | RowMargins


def _check_margin(margin: Margin) -> Margin:
    if isinstance(margin, RowMargins):
        return margin
    if not (isinstance(margin, (int, float, np.floating)) and math.isfinite(margin) and 0 <= margin < 0.5):
        raise InvalidInput(f"margin must be a fraction in [0, 0.5) of each constraint's range, got {margin!r}")
    return float(margin)


def _margin_at(margin: Margin, tau: np.ndarray, n_rows: int) -> np.ndarray:
    """The margin (fraction of range) of each row at each instant τ: (N, n_rows)."""
    tau = np.atleast_1d(np.asarray(tau, float))
    if isinstance(margin, RowMargins):
        out = margin(tau)
        if out.shape[1] != n_rows:
            raise InvalidInput(f"row margins have {out.shape[1]} rows, the problem {n_rows}")
        return out
    return np.full((tau.size, n_rows), margin)


def _instant_margins(margin: Margin, tau: np.ndarray, n_rows: int) -> np.ndarray:
    """Upper limits −margin of the instant-major rows (k·n_rows + i)."""
    return -_margin_at(margin, tau, n_rows).ravel()


def grid_times(n: int) -> np.ndarray:
    """N instants τ_k = k/(N−1), ends included (fractions of T)."""
    if not isinstance(n, (int, np.integer)) or n < 2:
        raise InvalidInput(f"grid size N must be an integer ≥ 2, got {n!r}")
    return np.linspace(0.0, 1.0, int(n))


class _Conditions:
    """The task's conditions as NLP rows with their bounds."""

    def __init__(self, problem: Problem):
        self.problem = problem
        n_j, ns = len(problem.robot.leg_joints), problem.basis.n_coefficients
        self.periodic = np.zeros((n_j if problem.task.periodic else 0, problem.n_x))  # q(T) − q(0) = 0, linear
        for j in range(self.periodic.shape[0]):
            self.periodic[j, j * ns], self.periodic[j, j * ns + ns - 1] = -1.0, 1.0
        zeros = np.zeros(self.periodic.shape[0])
        self.lower = np.concatenate([zeros] + [c.lower for c in problem.task.conditions])
        self.upper = np.concatenate([zeros] + [c.upper for c in problem.task.conditions])

    def hessian(self, x: np.ndarray, lam: np.ndarray) -> np.ndarray:
        out, start = np.zeros((x.size, x.size)), self.periodic.shape[0]
        for cond, rows in zip(self.problem.task.conditions, self.problem.conditions):
            out += rows.hessian(x, np.array([cond.tau]), lam[None, start:start + cond.size])
            start += cond.size
        return out

    def __call__(self, x: np.ndarray, gradient: bool):
        values, jacs = [self.periodic @ x], [self.periodic]
        for cond, rows in zip(self.problem.task.conditions, self.problem.conditions):
            v, j = rows(x, np.array([cond.tau]), gradient)
            values.append(v[0])
            jacs.append(None if j is None else j[0])
        return np.concatenate(values), (np.concatenate(jacs) if gradient else None)


class _InstantsRows:
    """Continuous rows g/scale at the instants τ, flattened instant-major; with `mask` (N, R) only the
    rows marked at each instant. Exact Hessian."""

    def __init__(self, problem: Problem, tau: np.ndarray, mask: np.ndarray | None = None):
        self.problem, self.tau = problem, np.asarray(tau, float)
        self.mask = np.ones((self.tau.size, len(problem.infos)), bool) if mask is None else mask
        self.flat = np.flatnonzero(self.mask.ravel())

    @property
    def size(self) -> int:
        return self.flat.size

    def __call__(self, x, gradient):
        problem = self.problem
        v, j = problem.continuous(x, self.tau, gradient)
        v = (v / problem.scales).ravel()[self.flat]
        if j is None:
            return v, None
        return v, (j / problem.scales[None, :, None]).reshape(-1, problem.n_x)[self.flat]

    def pattern(self) -> np.ndarray:
        """(rows, n_x) bool: the structural nonzeros of the rows' Jacobian."""
        return self.problem.continuous.pattern(self.tau).reshape(-1, self.problem.n_x)[self.flat]

    def hessian(self, x, lam_rows: np.ndarray) -> np.ndarray:
        """∇² Σ λ_kr g_r(τ_k)/scale_r for the multipliers of the rows handed over."""
        w = np.zeros(self.mask.size)
        w[self.flat] = lam_rows
        return self.problem.continuous.hessian(x, self.tau, w.reshape(self.tau.size, -1) / self.problem.scales[None, :])


def _solve(problem: Problem, continuous_rows, n_continuous: int, upper: np.ndarray, x0: np.ndarray, warm: bool,
           max_iter: int, options: dict | None = None, previous: nlp.NLPResult | None = None) -> nlp.NLPResult:
    """IPOPT on the task's conditions and the continuous rows (≤ `upper`), exact Hessian. `previous`:
    the solve of the same rows (new rows appended at the end) whose multipliers warm-start this one.

    Rows of kind "q" are left out: the coefficient bounds imply them for all t (convex hull). Rows at
    instants (not suprema) that are the two sides of one bound at one instant (dq_max/dq_min, ...) go
    to IPOPT as one two-sided row, −w − upper_min ≤ g_max/scale ≤ upper_max (w = 2·limit/scale, 1 without
    headroom): the same NLP with ~40 %
    fewer rows. (Handing IPOPT only the near-active rows was tried: slower here, restarts land in other
    local optima.)
    """
    cond = _Conditions(problem)
    lbx, ubx = problem.bounds()
    kinds = np.array([c.kind for c in problem.infos])
    n_g = kinds.size
    at_instants = isinstance(continuous_rows, _InstantsRows)
    flat = continuous_rows.flat if at_instants else np.arange(n_continuous)
    idx = np.flatnonzero(kinds[flat % n_g] != "q")
    lower, pattern = np.full(idx.size, -np.inf), None
    if at_instants:  # flat is increasing: find each max row's mirror at the same instant
        twins, width = problem.twins
        twin = twins[flat[idx] % n_g]
        partner = np.where(twin >= 0, flat[idx] - flat[idx] % n_g + twin, -1)
        where = np.clip(np.searchsorted(flat[idx], partner), 0, idx.size - 1)
        paired = (twin >= 0) & (flat[idx][where] == partner)
        lower[paired] = -width[flat[idx][paired] % n_g] - upper[idx[where[paired]]]
        keep = np.ones(idx.size, bool)
        keep[where[paired]] = False
        idx, lower = idx[keep], lower[keep]
        # declared Jacobian sparsity (B-spline support): a smaller KKT system for MUMPS
        pattern = np.vstack([np.ones((cond.lower.size, problem.n_x), bool), continuous_rows.pattern()[idx]])

    def rows(x, gradient):
        cv, cj = cond(x, gradient)
        gv, gj = continuous_rows(x, gradient)
        if not gradient:
            return np.concatenate([cv, gv[idx]]), None
        jac = np.vstack([cj, gj[idx]])
        if pattern is not None and np.any(jac[~pattern] != 0):
            raise AssertionError("a Jacobian entry outside its declared sparsity pattern is nonzero")
        return np.concatenate([cv, gv[idx]]), jac

    def hessian(x, sigma, lam):
        n_c = cond.lower.size
        full = np.zeros(n_continuous)
        full[idx] = lam[n_c:]  # a two-sided row's signed multiplier acts on its max row
        return sigma * problem.cost_hessian(x) + cond.hessian(x, lam[:n_c]) + continuous_rows.hessian(x, full)

    lbg = np.concatenate([cond.lower, lower])
    ubg = np.concatenate([cond.upper, upper[idx]])
    result = nlp.solve(problem.cost, rows, lbg.size, x0, lbx, ubx, lbg, ubg, max_iter=max_iter, warm=warm,
                       hessian=hessian, options=options, pattern=pattern, **_warm_multipliers(previous, lbg.size))
    result.rows = int(idx.size)
    return result


def _warm_multipliers(previous: nlp.NLPResult | None, n_rows: int) -> dict:
    if previous is None or previous.lam_g is None or previous.lam_g.size > n_rows:
        return {}
    lam = np.zeros(n_rows)
    lam[:previous.lam_g.size] = previous.lam_g
    return {"lam_g0": lam, "lam_x0": previous.lam_x}


def _certify(problem: Problem, x: np.ndarray, intervals: int) -> Certificate:
    motion = problem.motion(x)
    return problem.certifier.certify(motion, intervals=intervals, pieces=max(2, math.ceil(96 / intervals)))


def _finish(problem: Problem, method: str, x: np.ndarray, cert: Certificate, rounds: list[dict], start: float,
            n_constraints: int, margin: Margin, extra: dict | None = None) -> PlanResult:
    for r in rounds:
        r.pop("_nlp")  # kept for warm starts only; not part of the record
    seconds = {"solver": sum(r["solver_s"] for r in rounds), "evaluations": sum(r["evaluations_s"] for r in rounds),
               "certification": sum(r["certification_s"] for r in rounds), "total": time.perf_counter() - start}
    iterations = sum(r["iterations"] for r in rounds)
    cost = problem.cost(x, False)[0]
    solver = {"method": method, "nlp": "IPOPT (CasADi nlpsol), exact gradients and Hessian",
              "iterations": iterations, "rounds": rounds, "cpu_s": seconds, "n_constraints": n_constraints,
              **(extra or {})}
    unit = "s" if problem.task.cost == "duration" else "J"
    motion = problem.motion(x, cost={"name": problem.task.cost, "value": cost, "unit": unit},
                            margins={"fraction_of_range": margin if isinstance(margin, float) else margin.describe(),
                                     "planned_against": "limits shrunk by the margin",
                                     "certified_against": "true limits"},
                            certified=cert.certified, certificate=cert.to_dict(), solver=solver)
    return PlanResult(method, motion, cert, cost, iterations, n_constraints, seconds, rounds)


def _round(res: nlp.NLPResult, cert: Certificate | None, **extra) -> dict:
    out = {"iterations": res.iterations, "cost": res.cost, "status": res.status, "rows": res.rows,
           "solver_s": res.seconds - res.evaluation_seconds, "evaluations_s": res.evaluation_seconds,
           "certification_s": 0.0}
    if cert is not None:
        out.update(certification_s=cert.stats["seconds"], certificate=cert.status,
                   worst_margin_pct=float(cert.margins().min()))
    return {**out, **extra, "_nlp": res}


COARSE = 13  # grid of the preliminary solve that gives fine grids a start point


def _coarse_start(problem: Problem, margin: Margin, max_iter: int, progress: Progress, label: str,
                  rounds: list) -> np.ndarray:
    """The COARSE-grid optimum from the task's first guess (recorded as a round of its own)."""
    progress(f"{label}: start point from grid N={COARSE}")
    n_g = len(problem.infos)
    coarse = grid_times(COARSE)
    pre = _solve(problem, _InstantsRows(problem, coarse), COARSE * n_g, _instant_margins(margin, coarse, n_g),
                 problem.initial_guess(), False, max_iter)
    rounds.append(_round(pre, None, instants=COARSE, note="start point"))
    return pre.x


def grid(problem: Problem, n: int = 31, margin: Margin = DEFAULT_MARGIN, x0: np.ndarray | None = None,
         max_iter: int = 500, progress: Progress = _quiet) -> PlanResult:
    """Continuous constraints at N grid instants only; then certified over the N − 1 grid intervals.

    From the task's first guess, a grid finer than COARSE starts from the COARSE-grid optimum (its
    iterations and time are counted in the result): a start point nearer the solution."""
    tau, margin = grid_times(n), _check_margin(margin)
    start = time.perf_counter()
    n_g = len(problem.infos)
    rounds = []
    if x0 is None:
        x0 = _coarse_start(problem, margin, max_iter, progress, f"grid N={n}", rounds) if n > COARSE \
            else problem.initial_guess()
    progress(f"grid N={n}: optimising ({n * n_g} constraint rows)")
    res = _solve(problem, _InstantsRows(problem, tau), n * n_g, _instant_margins(margin, tau, n_g), x0,
                 bool(rounds), max_iter)
    progress(f"grid N={n}: {res.iterations} iterations, cost {res.cost:.5g}; certifying")
    cert = _certify(problem, res.x, n - 1)
    rounds.append(_round(res, cert, instants=n))
    return _finish(problem, "grid", res.x, cert, rounds, start, n * n_g + _n_conditions(problem), margin, {"grid": n})


def _n_conditions(problem: Problem) -> int:
    periodic = len(problem.robot.leg_joints) if problem.task.periodic else 0
    return periodic + sum(c.size for c in problem.task.conditions)


def hybrid(problem: Problem, n: int = 61, margin: Margin = DEFAULT_MARGIN, x0: np.ndarray | None = None,
           max_rounds: int = 10, max_iter: int = 500, progress: Progress = _quiet) -> PlanResult:
    """Thesis §4.7: grid N with per-instant tightenings v grown by the proven violations. Like `grid`,
    from the task's first guess a grid finer than COARSE starts from the COARSE-grid optimum (counted):
    measured, the energy step from the first guess ends in a 1.3 % worse local optimum."""
    tau, margin = grid_times(n), _check_margin(margin)
    start = time.perf_counter()
    n_g = len(problem.infos)
    v = np.zeros((n, n_g))  # tightening per grid instant and row, in units of each row's range
    rounds = []
    if x0 is None:
        x0 = _coarse_start(problem, margin, max_iter, progress, f"hybrid N={n}", rounds) if n > COARSE \
            else problem.initial_guess()
    x, started = x0, bool(rounds)
    for r in range(1, max_rounds + 1):
        progress(f"hybrid round {r}: optimising on {n} instants")
        upper = (-_margin_at(margin, tau, n_g) - v).ravel()
        res = _solve(problem, _InstantsRows(problem, tau), n * n_g, upper, x, r > 1 or started, max_iter,
                     previous=rounds[-1]["_nlp"] if r > 1 else None)
        x = res.x
        cert = _certify(problem, x, n - 1)
        sup = np.maximum(cert.upper / problem.scales[:, None], 0).T  # (n − 1 intervals, rows)
        mu = np.zeros_like(v)
        mu[:-1] = sup
        mu[1:] = np.maximum(mu[1:], sup)
        rounds.append(_round(res, cert, instants=n, max_violation_pct=float(mu.max() * 100)))
        progress(f"hybrid round {r}: cost {res.cost:.5g}, {cert.status} (worst margin "
                 f"{rounds[-1]['worst_margin_pct']:.3g} %)")
        if cert.certified:
            break
        v += mu
    return _finish(problem, "hybrid", x, cert, rounds, start, n * n_g + _n_conditions(problem), margin, {"grid": n})


def exchange(problem: Problem, n: int = 13, margin: Margin = DEFAULT_MARGIN, x0: np.ndarray | None = None,
             max_rounds: int = 12, max_iter: int = 500, progress: Progress = _quiet, accept: float = 0.5) -> PlanResult:
    """Grid N (every row), then for each constraint whose certified bound over an interval is above
    −accept·margin of its range (at its maximiser), that constraint (only) at its maximiser instant;
    repeat until certified and no such bound is left (or no new instant)."""
    base, margin = grid_times(n), _check_margin(margin)
    start = time.perf_counter()
    x = problem.initial_guess() if x0 is None else x0
    n_g = len(problem.infos)
    extra_tau, extra_row = np.zeros(0), np.zeros(0, int)
    rounds = []
    for r in range(1, max_rounds + 1):
        tau = np.concatenate([base, extra_tau])
        mask = np.zeros((tau.size, n_g), bool)
        mask[:base.size] = True
        mask[base.size + np.arange(extra_tau.size), extra_row] = True
        rows = _InstantsRows(problem, tau, mask)
        progress(f"exchange round {r}: optimising ({n} instants + {extra_tau.size} constraint-instants)")
        res = _solve(problem, rows, rows.size, _instant_margins(margin, tau, n_g)[rows.flat], x, r > 1, max_iter,
                     previous=rounds[-1]["_nlp"] if rounds else None)
        x = res.x
        cert = _certify(problem, x, n - 1)
        at = np.clip(np.nan_to_num(cert.at / x[-1]), 0.0, 1.0)  # (R, K) maximiser instants
        wanted = _margin_at(margin, at.ravel(), n_g)[np.arange(at.size), np.repeat(np.arange(n_g), at.shape[1])]
        row, interval = np.nonzero(cert.upper > -accept * wanted.reshape(at.shape) * problem.scales[:, None])
        new_tau = at[row, interval]
        known = {(round(t, 12), int(i)) for t, i in zip(extra_tau, extra_row)}
        fresh = [(t, i) for t, i in zip(new_tau, row) if np.isfinite(t) and (round(t, 12), int(i)) not in known]
        rounds.append(_round(res, cert, instants=int(tau.size), added=len(fresh)))
        progress(f"exchange round {r}: cost {res.cost:.5g}, {cert.status}, +{len(fresh)} constraint-instants")
        if not fresh or (cert.certified and accept <= 0.5):
            break
        extra_tau = np.concatenate([extra_tau, [t for t, _ in fresh]])
        extra_row = np.concatenate([extra_row, [i for _, i in fresh]]).astype(int)
    return _finish(problem, "exchange", x, cert, rounds, start, rows.size + _n_conditions(problem), margin,
                   {"grid": n, "added": [{"tau": float(t), "constraint": problem.infos[i].name}
                                         for t, i in zip(extra_tau, extra_row)]})


class _SupremumRows:
    """Rows Sup_{τ ∈ [τ]_k} g_i(X, τ)/scale_i over K intervals (thesis §4.5, eq. 4.21), made smooth.

    At every X: (1) an interval branch and bound (to `tightness` of each range) proves Sup ≤ (its best
    rigorous point value) + tightness; (2) the local maxima of g_i over each interval are located (a
    grid of GRID points per interval and every knot; knots are where q⃛ jumps) and polished by Newton
    steps in τ between neighbouring grid points; (3) the row handed to IPOPT is their log-sum-exp
    V = β⁻¹ log Σ_c exp(β g_c) ≥ max_c g_c ≥ (the branch and bound's point value) − SLACK (a maximum
    the grid missed joins the candidates), so V ≤ −margin with tightness + SLACK < margin proves
    Sup ≤ 0 (the final certificate checks it independently).

    Why not the plain maximum: when two local maxima of one interval trade places the maximum has a
    kink (and the best of the dyadic points a bisection happens to evaluate jumps with X), and IPOPT's
    iterates stall there. V is smooth as long as the set of local maxima does not change: gradient
    Σ w_c ∂g/∂X(τ_c) (w = softmax(β g)); Hessian Σ w_c (g_XX − g_Xτ g_Xτᵀ/g_ττ)_c (the implicit τ_c(X)
    at interior maxima) + β Cov_w(∂g/∂X)."""

    STEP = 1e-5  # finite-difference step in τ (Newton polish, g_Xτ, g_ττ)
    GRID = 8  # grid points per interval that seed the local maxima
    BETA = 2e4  # log-sum-exp sharpness, per unit of each constraint's range: V − max ≤ log(n)/β
    SLACK = 1e-7  # of each range: a branch-and-bound point above the polished maxima by more is a missed maximum

    def __init__(self, problem: Problem, intervals: int, tightness: float, progress: Progress = _quiet):
        self.problem, self.intervals, self.tightness, self.progress = problem, intervals, tightness, progress
        self.seconds, self.fallbacks, self.evaluations, self._key, self._grads = 0.0, 0, 0, None, None
        k, knots = intervals, problem.basis.breakpoints
        grids = [np.unique(np.concatenate([np.linspace(j / k, (j + 1) / k, self.GRID + 1),
                                           knots[(knots > j / k) & (knots < (j + 1) / k)]])) for j in range(k)]
        grids = [g[np.r_[True, np.diff(g) > 1e-9]] for g in grids]  # a knot on a grid point counts once
        width = max(g.size for g in grids)
        self._grid = np.full((k, width), np.nan)  # (K, G) τ, NaN-padded
        for j, g in enumerate(grids):
            self._grid[j, :g.size] = g

    def _g(self, x: np.ndarray, tau: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """g_rows[c](X, τ_c)/scale for paired arrays τ, rows."""
        unique, index = np.unique(tau, return_inverse=True)
        values, _ = self.problem.continuous(x, unique, False)
        return values[index, rows] / self.problem.scales[rows]

    def _polish(self, x, tau, lo, hi, rows):
        """Newton steps on g_rows(X, ·) inside [lo, hi] from τ, each accepted only if g increases."""
        h = self.STEP
        g0 = self._g(x, tau, rows)
        for _ in range(6):  # a parabola through 3 points inside the segment, around (or next to) τ
            c = np.minimum(np.maximum(tau, lo + h), hi - h)
            gm, gc, gp = (self._g(x, c + d, rows) for d in (-h, 0.0, h))
            d1, d2 = (gp - gm) / (2 * h), (gp - 2 * gc + gm) / h**2
            with np.errstate(all="ignore"):
                trial = np.where(d2 < 0, c - d1 / d2, np.where(d1 > 0, hi, lo))
            trial = np.clip(np.nan_to_num(trial, nan=0.0), lo, hi)
            g1 = self._g(x, trial, rows)
            better = g1 > g0
            tau, g0 = np.where(better, trial, tau), np.where(better, g1, g0)
        return tau, g0, (tau > lo + 2 * h) & (tau < hi - 2 * h)

    def _candidates(self, x, bb_tau, bb_value):
        """The polished local maxima of every (interval, row): group (= row k·R + i), τ, g/scale, interior."""
        k, n_r = self.intervals, len(self.problem.infos)
        flat = self._grid.ravel()
        ok = np.isfinite(flat)
        vals = np.full((flat.size, n_r), -np.inf)
        v, _ = self.problem.continuous(x, flat[ok], False)
        vals[ok] = v / self.problem.scales
        vals = vals.reshape(k, -1, n_r)
        pad = np.full((k, 1, n_r), -np.inf)
        left, right = np.concatenate([pad, vals[:, :-1]], 1), np.concatenate([vals[:, 1:], pad], 1)
        j, p, r = np.nonzero(np.isfinite(vals) & (vals >= left) & (vals >= right))
        grid = np.concatenate([self._grid[:, :1], self._grid, self._grid[:, -1:]], 1)  # edge-padded
        tau_p, tau_l, tau_r = grid[j, p + 1], grid[j, p], grid[j, p + 2]
        tau_r = np.where(np.isnan(tau_r), tau_p, tau_r)
        best = None
        for lo, hi in ((tau_l, tau_p), (tau_p, tau_r)):  # the two smooth segments next to the grid point
            t, g, inner = self._polish(x, tau_p, lo, hi, r)
            best = (t, g, inner) if best is None else tuple(np.where(g > best[1], new, old)
                                                             for new, old in zip((t, g, inner), best))
        group = j * n_r + r
        tau, value, interior = best
        # A maximum the grid missed (narrower than its spacing): the branch and bound's point, polished
        # in its piece, joins the candidates — never a row below the proven point value.
        top = np.full(k * n_r, -np.inf)
        np.maximum.at(top, group, value)
        missed = np.flatnonzero(bb_value > top + self.SLACK)
        if missed.size:
            self.fallbacks += missed.size
            t_bb = bb_tau[missed]
            gj = self._grid[missed // n_r]
            right_i = np.array([np.searchsorted(g[np.isfinite(g)], t, side="left") for g, t in zip(gj, t_bb)])
            right_i = np.clip(right_i, 1, np.isfinite(gj).sum(1) - 1)
            lo_b, hi_b = gj[np.arange(missed.size), right_i - 1], gj[np.arange(missed.size), right_i]
            t, g, inner = self._polish(x, np.clip(t_bb, lo_b, hi_b), lo_b, hi_b, missed % n_r)
            group, tau = np.concatenate([group, missed]), np.concatenate([tau, t])
            value, interior = np.concatenate([value, g]), np.concatenate([interior, inner])
        order = np.lexsort((tau, group))
        group, tau, value, interior = group[order], tau[order], value[order], interior[order]
        distinct = np.r_[True, (group[1:] != group[:-1]) | (np.diff(tau) > 1e-9)]
        assert np.unique(group).size == k * n_r  # every row has its grid maximum
        return group[distinct], tau[distinct], value[distinct], interior[distinct]

    def _bounds(self, x):
        key = x.tobytes()
        if key != self._key:
            start = time.perf_counter()
            cert = self.problem.certifier.certify(self.problem.motion(x), intervals=self.intervals,
                                                  tightness=self.tightness, decide=False)
            bb_tau = np.clip(np.nan_to_num(cert.at / x[-1], nan=0.0), 0.0, 1.0).T.ravel()  # interval-major
            bb_value = (cert.lower / self.problem.scales[:, None]).T.ravel()
            group, tau, value, interior = self._candidates(x, bb_tau, bb_value)
            starts = np.r_[0, np.flatnonzero(np.diff(group)) + 1]
            counts = np.diff(np.r_[starts, value.size])
            top = np.maximum.reduceat(value, starts)
            e = np.exp(self.BETA * (value - np.repeat(top, counts)))
            total = np.add.reduceat(e, starts)
            self._c = (group, tau, interior, e / np.repeat(total, counts), starts)  # weights: softmax per row
            self._value = top + np.log(total) / self.BETA
            self._key, self._grads = key, None
            self.seconds += time.perf_counter() - start
            self.evaluations += 1
            if self.evaluations % 10 == 0:
                self.progress(f"guaranteed: {self.evaluations} evaluations of the suprema ({self.seconds:.0f} s of "
                              f"interval analysis), T = {x[-1]:.5g} s, worst row {self._value.max():+.2e}")
        return self._value

    def _candidate_gradients(self, x):
        """∂(g/scale)/∂X at every candidate (C, n_x), for the X of the last `_bounds` (cached)."""
        if self._grads is None:
            group, tau, _, _, _ = self._c
            rows = group % len(self.problem.infos)
            unique, index = np.unique(tau, return_inverse=True)
            _, jac = self.problem.continuous(x, unique, True)  # (U, R, n_x)
            self._grads = jac[index, rows] / self.problem.scales[rows, None]
        return self._grads

    def __call__(self, x, gradient):
        value = self._bounds(x).copy()
        if not gradient:
            return value, None
        _, _, _, w, starts = self._c
        return value, np.add.reduceat(w[:, None] * self._candidate_gradients(x), starts, axis=0)

    def hessian(self, x, lam_rows):
        self._bounds(x)
        problem, n_r, h = self.problem, len(self.problem.infos), self.STEP
        group, tau, interior, w, starts = self._c
        rows, lam = group % n_r, lam_rows[group] * w  # each candidate's share of its row's multiplier
        unique, index = np.unique(tau, return_inverse=True)
        weights = np.zeros((unique.size, n_r))
        np.add.at(weights, (index, rows), lam / problem.scales[rows])
        out = problem.continuous.hessian(x, unique, weights)
        sel = np.flatnonzero(interior & (lam != 0))
        if sel.size:  # implicit τ_c(X) at interior maxima: + λ g_Xτ g_Xτᵀ / (−g_ττ)
            t, rs = tau[sel], rows[sel]
            _, jp = problem.continuous(x, t + h, True)
            _, jm = problem.continuous(x, t - h, True)
            g_xt = (jp[np.arange(sel.size), rs] - jm[np.arange(sel.size), rs]) / (2 * h)
            g = [self._g(x, t + d, rs) for d in (-h, 0.0, h)]
            g_tt = (g[0] - 2 * g[1] + g[2]) / h**2 * problem.scales[rs]
            c = np.where(g_tt < 0, lam[sel] / problem.scales[rs] / np.where(g_tt < 0, -g_tt, 1.0), 0.0)
            out += np.einsum("k,kx,ky->xy", c, g_xt, g_xt)
        several = np.flatnonzero(np.diff(np.r_[starts, group.size]) > 1)
        if several.size and np.any(lam_rows != 0):  # log-sum-exp: + λ β Cov_w(∇g)
            grads = self._candidate_gradients(x)
            mean = np.add.reduceat(w[:, None] * grads, starts, axis=0)
            dev = grads - mean[np.searchsorted(starts, np.arange(group.size), side="right") - 1]
            out += self.BETA * np.einsum("c,cx,cy->xy", lam, dev, dev)
        return out


def guaranteed(problem: Problem, intervals: int = 48, margin: float = DEFAULT_MARGIN, x0: np.ndarray | None = None,
               max_iter: int = 150, progress: Progress = _quiet) -> PlanResult:
    """Thesis §4.5: the optimiser sees the suprema of every continuous constraint over K intervals,
    each evaluation an interval branch and bound (to a quarter of the margin), as smooth rows
    (`_SupremumRows`). Starts from the COARSE-grid optimum (counted in the result).

    K = 48 by default. Measured on the HOAP-3 step (duration): K = 12, 24, 36, 48 converge (68, 53, 60,
    60 iterations after the start point, 1–1.5 min); K = 6 (the thesis's) stalls, IPOPT's barrier
    parameter stuck near 1e-4 at T ≈ 0.155 s (150 iterations, 4.5 min): with long intervals a row often
    holds two separated maxima (e.g. a torque peaking at both ends of its interval, at two knots), and
    even the smoothed supremum is nearly kinked wherever they trade places."""
    margin = _check_margin(margin)
    if not isinstance(margin, float):
        raise InvalidInput("the guaranteed method takes one margin (a number), not a profile")
    if not isinstance(intervals, (int, np.integer)) or intervals < 1:
        raise InvalidInput(f"intervals K must be an integer ≥ 1, got {intervals!r}")
    if margin <= 0:
        raise InvalidInput("the guaranteed method needs a margin > 0 (the bisection tolerance is a quarter of it)")
    start = time.perf_counter()
    n_g = len(problem.infos)
    rounds = []
    if x0 is None:
        x0 = _coarse_start(problem, margin, max_iter, progress, "guaranteed", rounds)
    progress(f"guaranteed: optimising on interval suprema over {intervals} intervals")
    sup = _SupremumRows(problem, intervals, margin / 4, progress)
    res = _solve(problem, sup, intervals * n_g, np.full(intervals * n_g, -margin), x0, True, max_iter)
    cert = _certify(problem, res.x, intervals)
    rounds.append(_round(res, cert, intervals=intervals, interval_analysis_s=sup.seconds))
    progress(f"guaranteed: cost {res.cost:.5g}, {cert.status}")
    return _finish(problem, "guaranteed", res.x, cert, rounds, start, intervals * n_g + _n_conditions(problem),
                   margin, {"intervals": intervals, "tightness": margin / 4})


def plan(problem: Problem, method: str = "exchange", progress: Progress = _quiet, **options) -> PlanResult:
    """Plan `problem` with one of METHODS (options as in that method's function)."""
    functions = {"grid": grid, "guaranteed": guaranteed, "hybrid": hybrid, "exchange": exchange}
    if method not in functions:
        raise InvalidInput(f"unknown planning method {method!r}; expected one of {METHODS}")
    return functions[method](problem, progress=progress, **options)
