"""`hybrid(problem, N)`: the thesis's hybrid discretisation (§4.7, eqs 4.22–4.23)."""

from __future__ import annotations

import time

import numpy as np

from safemotion.plan.discretise import (
    COARSE, DEFAULT_MARGIN, Margin, PlanResult, Progress, _InstantsRows, _certify, _check_margin, _coarse_start,
    _finish, _margin_at, _n_conditions, _quiet, _round, _solve, grid_times)
from safemotion.plan.problem import Problem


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
