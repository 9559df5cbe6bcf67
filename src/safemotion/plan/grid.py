"""`grid(problem, N)`: the continuous constraints at N instants (thesis §4.3.2), then certified."""

from __future__ import annotations

import time

import numpy as np

from safemotion.plan.discretise import (
    COARSE, DEFAULT_MARGIN, Margin, PlanResult, Progress, _InstantsRows, _certify, _check_margin, _coarse_start,
    _finish, _instant_margins, _n_conditions, _quiet, _round, _solve, grid_times)
from safemotion.plan.problem import Problem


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
