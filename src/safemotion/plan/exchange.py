"""`exchange(problem, N)` (ours): grid optimisation, interval verification, maximiser instants added."""

from __future__ import annotations

import time

import numpy as np

from safemotion.plan.discretise import (
    DEFAULT_MARGIN, Margin, PlanResult, Progress, _InstantsRows, _certify, _check_margin, _finish,
    _instant_margins, _margin_at, _n_conditions, _quiet, _round, _solve, grid_times)
from safemotion.errors import InvalidInput
from safemotion.plan.problem import Problem
from safemotion.trajectory.motion import Motion


def exchange(problem: Problem, n: int = 13, margin: Margin = DEFAULT_MARGIN, x0: np.ndarray | None = None,
             max_rounds: int = 12, max_iter: int = 500, progress: Progress = _quiet, accept: float = 0.5,
             warm: Motion | None = None) -> PlanResult:
    """Grid N (every row), then for each constraint whose certified bound over an interval is above
    −accept·margin of its range (at its maximiser), that constraint (only) at its maximiser instant;
    repeat until certified and no such bound is left (or no new instant). `warm`: a motion planned before
    (by this method, for this or a nearby task): its parameters start the solve and the constraint-instants
    it added (matched by constraint name; others are ignored) are there from the first round."""
    base, margin = grid_times(n), _check_margin(margin)
    start = time.perf_counter()
    n_g = len(problem.infos)
    extra_tau, extra_row = np.zeros(0), np.zeros(0, int)
    if warm is not None:
        x0, extra_tau, extra_row = _warm_start(problem, warm)
    x = problem.initial_guess() if x0 is None else x0
    rounds = []
    for r in range(1, max_rounds + 1):
        tau = np.concatenate([base, extra_tau])
        mask = np.zeros((tau.size, n_g), bool)
        mask[:base.size] = True
        mask[base.size + np.arange(extra_tau.size), extra_row] = True
        rows = _InstantsRows(problem, tau, mask)
        progress(f"exchange round {r}: optimising ({n} instants + {extra_tau.size} constraint-instants)")
        res = _solve(problem, rows, rows.size, _instant_margins(margin, tau, n_g)[rows.flat], x, r > 1 or warm is not None, max_iter,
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


def _warm_start(problem: Problem, warm: Motion) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x0, instants τ ∈ [0, 1], row indices) from a motion planned before, its joints read by name."""
    motion = warm.for_robot(problem.robot)
    x0 = motion.parameters
    if x0.shape != problem.initial_guess().shape or motion.support != problem.task.support:
        raise InvalidInput(f"the warm-start motion ({motion.support} support, {x0.size} parameters) does not fit "
                           f"this problem ({problem.task.support} support, {problem.initial_guess().size} parameters)")
    rows = {info.name: k for k, info in enumerate(problem.infos)}
    added = [(float(a["tau"]), rows[a["constraint"]]) for a in (motion.solver or {}).get("added", [])
             if a.get("constraint") in rows and 0.0 <= float(a.get("tau", -1.0)) <= 1.0]
    return x0, np.array([t for t, _ in added]), np.array([r for _, r in added], int)
