"""`grid(problem, N)`: the continuous constraints at N instants (thesis §4.3.2), then certified."""

from __future__ import annotations

import time

import numpy as np

from safemotion.plan.margins import DEFAULT_MARGIN, Margin, check_margin, instant_limits
from safemotion.plan.problem import Problem
from safemotion.plan.result import PlanResult, Progress, Round, certify, finish, quiet
from safemotion.plan.rows import InstantRows, grid_times
from safemotion.plan.solve import SolveOptions, solve

COARSE = 13  # grid of the preliminary solve that gives fine grids a start point


def coarse_start(problem: Problem, margin: Margin, max_iter: int, progress: Progress, label: str) -> Round:
    """The COARSE-grid optimum from the task's first guess, a round of its own (a start point nearer the
    solution for finer grids; its iterations and time count in their result)."""
    progress(f"{label}: start point from grid N={COARSE}")
    coarse = grid_times(COARSE)
    pre = solve(
        problem,
        InstantRows(problem, coarse),
        instant_limits(margin, coarse, len(problem.infos)),
        problem.initial_guess(),
        SolveOptions(max_iter),
    )
    return Round.of(pre, None, instants=COARSE, note="start point")


def grid(
    problem: Problem,
    n: int = 31,
    margin: Margin = DEFAULT_MARGIN,
    x0: np.ndarray | None = None,
    max_iter: int = 500,
    progress: Progress = quiet,
) -> PlanResult:
    """Continuous constraints at N grid instants only; then certified over the N − 1 grid intervals.
    From the task's first guess, a grid finer than COARSE starts from `coarse_start`."""
    tau, margin = grid_times(n), check_margin(margin)
    start = time.perf_counter()
    n_g = len(problem.infos)
    coarse = x0 is None and n > COARSE
    rounds = [coarse_start(problem, margin, max_iter, progress, f"grid N={n}")] if coarse else []
    x0 = rounds[0].nlp.x if rounds else problem.initial_guess() if x0 is None else x0
    progress(f"grid N={n}: optimising ({n * n_g} constraint rows)")
    res = solve(
        problem,
        InstantRows(problem, tau),
        instant_limits(margin, tau, n_g),
        x0,
        SolveOptions(max_iter, warm=bool(rounds)),
    )
    progress(f"grid N={n}: {res.iterations} iterations, cost {res.cost:.5g}; certifying")
    cert = certify(problem, res.x, n - 1)
    rounds.append(Round.of(res, cert, instants=n))
    return finish(problem, "grid", cert, rounds, start, n * n_g, margin, {"grid": n})
