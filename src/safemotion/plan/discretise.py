"""Shared machinery of the discretisations (see plan.methods): margins, the NLP rows at instants, one IPOPT
solve, the result record."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from safemotion.certify.binding import bind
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

    def subset(self, keep: np.ndarray) -> "_InstantsRows":
        """The same instants, only the rows self.flat[keep]."""
        mask = np.zeros(self.mask.size, bool)
        mask[self.flat[keep]] = True
        return _InstantsRows(self.problem, self.tau, mask.reshape(self.mask.shape))

    def __call__(self, x, gradient):
        problem = self.problem
        if not gradient:
            v, _ = problem.continuous(x, self.tau, False)
            return (v / problem.scales).ravel()[self.flat], None
        instants, rows = np.divmod(self.flat, len(problem.infos))
        v, j = problem.continuous.at_pairs(x, self.tau, instants, rows)
        scale = problem.scales[rows]
        return v / scale, j / scale[:, None]

    def pattern(self) -> np.ndarray:
        """(rows, n_x) bool: the structural nonzeros of the rows' Jacobian."""
        return self.problem.continuous.pattern(self.tau).reshape(-1, self.problem.n_x)[self.flat]

    def hessian(self, x, lam_rows: np.ndarray) -> np.ndarray:
        """∇² Σ λ_kr g_r(τ_k)/scale_r for the multipliers of the rows handed over."""
        w = np.zeros(self.mask.size)
        w[self.flat] = lam_rows
        return self.problem.continuous.hessian(x, self.tau, w.reshape(self.tau.size, -1) / self.problem.scales[None, :])


def _solve(problem: Problem, continuous_rows, n_continuous: int, upper: np.ndarray, x0: np.ndarray, warm: bool,
           max_iter: int, options: dict | None = None, previous: nlp.NLPResult | None = None,
           predict: bool = False) -> nlp.NLPResult:
    """IPOPT on the task's conditions and the continuous rows (≤ `upper`), exact Hessian. `previous`:
    the solve of the same rows (new rows appended at the end) whose multipliers warm-start this one;
    `predict`: IPOPT starts one SQP step from there (`nlp.sqp_step`).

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
    upper_rows = upper[idx]
    if at_instants:  # only the rows handed over are evaluated (their chain rule is most of the work)
        continuous_rows, idx, n_continuous = continuous_rows.subset(idx), np.arange(idx.size), idx.size
    if hasattr(continuous_rows, "pattern"):  # declared Jacobian sparsity (B-spline support): a smaller KKT for MUMPS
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
    ubg = np.concatenate([cond.upper, upper_rows])
    result = nlp.solve(problem.cost, rows, lbg.size, x0, lbx, ubx, lbg, ubg, max_iter=max_iter, warm=warm,
                       hessian=hessian, options=options, pattern=pattern, predict=predict,
                       **_warm_multipliers(previous, lbg.size))
    result.rows = int(idx.size)
    return result


def _warm_multipliers(previous: nlp.NLPResult | None, n_rows: int) -> dict:
    if previous is None or previous.lam_g is None or previous.lam_g.size > n_rows:
        return {}
    lam = np.zeros(n_rows)
    lam[:previous.lam_g.size] = previous.lam_g
    return {"lam_g0": lam, "lam_x0": previous.lam_x}


def row_values(problem: Problem, x: np.ndarray, tau: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """g_rows[c](X, τ_c)/scale for paired arrays of normalised instants τ and row indices."""
    unique, index = np.unique(tau, return_inverse=True)
    values, _ = problem.continuous(x, unique, False)
    return values[index, rows] / problem.scales[rows]


def polish_maxima(problem: Problem, x: np.ndarray, tau: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                  rows: np.ndarray, step: float = 1e-5) -> tuple[np.ndarray, np.ndarray]:
    """Newton steps on g_rows(X, ·) inside [lo, hi] (normalised time; g smooth there) from τ, each accepted
    only if g increases: (τ, g/scale) of the local maxima, all pairs at once."""
    h = step
    g0 = row_values(problem, x, tau, rows)
    for _ in range(6):  # a parabola through 3 points inside the segment, around (or next to) τ
        c = np.minimum(np.maximum(tau, lo + h), hi - h)
        gm, gc, gp = (row_values(problem, x, c + d, rows) for d in (-h, 0.0, h))
        d1, d2 = (gp - gm) / (2 * h), (gp - 2 * gc + gm) / h**2
        with np.errstate(all="ignore"):
            trial = np.where(d2 < 0, c - d1 / d2, np.where(d1 > 0, hi, lo))
        trial = np.clip(np.nan_to_num(trial, nan=0.0), lo, hi)
        g1 = row_values(problem, x, trial, rows)
        better = g1 > g0
        tau, g0 = np.where(better, trial, tau), np.where(better, g1, g0)
    return tau, g0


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
                            solver=solver)
    motion = bind(problem.robot, motion, cert)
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



def _n_conditions(problem: Problem) -> int:
    periodic = len(problem.robot.leg_joints) if problem.task.periodic else 0
    return periodic + sum(c.size for c in problem.task.conditions)

