"""One IPOPT solve of a discretised plan: the task's conditions and the continuous rows (`rows.ipopt_rows`)
below their limits, the cost, the coefficient and duration bounds; exact gradients and Hessian."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from safemotion.plan import nlp
from safemotion.plan.problem import Problem
from safemotion.plan.rows import Conditions, ContinuousRows, ipopt_rows


@dataclass(frozen=True)
class SolveOptions:
    """How IPOPT starts and how long it may run (the problem itself is the rows and their limits)."""

    max_iter: int = 500
    warm: bool = False  # the start point is near an optimum: a small initial barrier parameter
    previous: nlp.NLPResult | None = None  # a solve of these rows (new ones appended): its multipliers start
    predict: bool = False  # IPOPT starts one SQP step from `previous` (`nlp.sqp_step`)
    ipopt: Mapping[str, object] | None = None  # IPOPT options over `nlp`'s (names without "ipopt.")


def solve(
    problem: Problem,
    rows: ContinuousRows,
    upper: np.ndarray,
    x0: np.ndarray,
    options: SolveOptions = SolveOptions(),
) -> nlp.NLPResult:
    """IPOPT from X = x0 on the task's conditions and the continuous `rows` ≤ `upper` (fractions of each
    range), as handed over by `ipopt_rows`, with the declared Jacobian sparsity (a smaller KKT system for
    MUMPS) and the exact Hessian. The result's `rows`: how many continuous rows IPOPT saw."""
    cond = Conditions(problem)
    lbx, ubx = problem.bounds()
    rows, idx, lower, upper = ipopt_rows(problem, rows, upper)
    pattern = np.vstack([np.ones((cond.size, problem.n_x), bool), rows.pattern()[idx]])

    def values(x: np.ndarray, gradient: bool) -> tuple[np.ndarray, np.ndarray | None]:
        cv, cj = cond(x, gradient)
        gv, gj = rows(x, gradient)
        if not gradient:
            return np.concatenate([cv, gv[idx]]), None
        jac = np.vstack([cj, gj[idx]])
        if np.any(jac[~pattern] != 0):
            raise AssertionError("a Jacobian entry outside its declared sparsity pattern is nonzero")
        return np.concatenate([cv, gv[idx]]), jac

    def hessian(x: np.ndarray, sigma: float, lam: np.ndarray) -> np.ndarray:
        full = np.zeros(rows.size)
        full[idx] = lam[cond.size :]  # a two-sided row's signed multiplier acts on its max row
        return sigma * problem.cost_hessian(x) + cond.hessian(x, lam[: cond.size]) + rows.hessian(x, full)

    lbg = np.concatenate([cond.lower, lower])
    ubg = np.concatenate([cond.upper, upper])
    result = nlp.solve(
        problem.cost,
        values,
        lbg.size,
        x0,
        lbx,
        ubx,
        lbg,
        ubg,
        max_iter=options.max_iter,
        warm=options.warm,
        hessian=hessian,
        pattern=pattern,
        predict=options.predict,
        options=None if options.ipopt is None else dict(options.ipopt),
        **_warm_multipliers(options.previous, lbg.size),
    )
    result.rows = int(idx.size)
    return result


def _warm_multipliers(previous: nlp.NLPResult | None, n_rows: int) -> dict:
    """IPOPT's start multipliers from a solve of the first of these `n_rows` rows (0 for those appended)."""
    if previous is None or previous.lam_g is None or previous.lam_g.size > n_rows:
        return {}
    lam = np.zeros(n_rows)
    lam[: previous.lam_g.size] = previous.lam_g
    return {"lam_g0": lam, "lam_x0": previous.lam_x}
