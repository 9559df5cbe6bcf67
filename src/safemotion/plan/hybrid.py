"""`hybrid(problem, N)`: the thesis's hybrid discretisation (§4.7, eqs 4.22–4.23)."""

from __future__ import annotations

import time

import numpy as np

from safemotion.plan.grid import COARSE, coarse_start
from safemotion.plan.margins import DEFAULT_MARGIN, Margin, check_margin, margin_at, tightening_step
from safemotion.plan.problem import Problem
from safemotion.plan.result import PlanResult, Progress, Round, certify, finish, quiet
from safemotion.plan.rows import InstantRows, grid_times
from safemotion.plan.solve import SolveOptions, solve


def hybrid(
    problem: Problem,
    n: int = 61,
    margin: Margin = DEFAULT_MARGIN,
    x0: np.ndarray | None = None,
    max_rounds: int = 10,
    max_iter: int = 500,
    progress: Progress = quiet,
) -> PlanResult:
    """Thesis §4.7: grid N with per-instant tightenings v grown by the proven violations (`tightening_step`).
    Like `grid`, from the task's first guess a grid finer than COARSE starts from `coarse_start`:
    measured, the energy step from the first guess ends in a 1.3 % worse local optimum."""
    tau, margin = grid_times(n), check_margin(margin)
    start = time.perf_counter()
    n_g = len(problem.infos)
    v = np.zeros((n, n_g))  # tightening per grid instant and row, in units of each row's range
    coarse = x0 is None and n > COARSE
    rounds = [coarse_start(problem, margin, max_iter, progress, f"hybrid N={n}")] if coarse else []
    x = rounds[0].nlp.x if rounds else problem.initial_guess() if x0 is None else x0
    started = bool(rounds)
    for r in range(1, max_rounds + 1):
        progress(f"hybrid round {r}: optimising on {n} instants")
        upper = (-margin_at(margin, tau, n_g) - v).ravel()
        res = solve(
            problem,
            InstantRows(problem, tau),
            upper,
            x,
            SolveOptions(max_iter, warm=r > 1 or started, previous=rounds[-1].nlp if r > 1 else None),
        )
        x = res.x
        cert = certify(problem, x, n - 1)
        mu = tightening_step(cert.upper / problem.scales[:, None])
        rounds.append(Round.of(res, cert, instants=n, max_violation_pct=float(mu.max() * 100)))
        progress(
            f"hybrid round {r}: cost {res.cost:.5g}, {cert.status} (worst margin "
            f"{rounds[-1].worst_margin_pct:.3g} %)"
        )
        if cert.certified:
            break
        v += mu
    return finish(problem, "hybrid", cert, rounds, start, n * n_g, margin, {"grid": n})
