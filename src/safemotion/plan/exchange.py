"""`exchange(problem, N)` (ours): grid optimisation, interval verification, maximiser instants added."""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from safemotion.certify.certificate import Certificate
from safemotion.errors import InfeasibleTask, InvalidInput, SolverFailed
from safemotion.plan.margins import DEFAULT_MARGIN, Margin, check_margin, instant_limits, margin_at
from safemotion.plan.nlp import NLPResult
from safemotion.plan.problem import Problem
from safemotion.plan.result import PlanResult, Progress, Round, certify, finish, quiet
from safemotion.plan.rows import InstantRows, grid_times, polish_maxima
from safemotion.plan.solve import SolveOptions, solve
from safemotion.trajectory.motion import Motion

# IPOPT options of round 1 from the task's first guess: δ_c on the constraint block at every iteration, as
# the warm rounds have (`nlp`): the minimum-time step's optima have more active rows than variables, the
# Jacobian rank-deficient near them, and without it IPOPT's way there from the first guess is erratic.
# Measured, round 1 of the minimum-time step from T0 = 0.5 … 0.8 s (six starts): G1 266 → 114 iterations on
# average (one start at the 500-iteration limit before, none after; 2 restoration phases → none from 0.6 s),
# Talos 62 → 45, HOAP-3 33 → 34; from the task's own T0 = 0.6 s: G1 167 → 107, Talos 70 → 44, HOAP-3
# 33 → 39, each to the same optimum.
COLD_START = {"perturb_always_cd": "yes"}


def _solve(problem: Problem, rows, limits, x, options: SolveOptions, progress: Progress) -> NLPResult:
    """`solve`; a round with COLD_START's options that IPOPT gives up on is solved again without them
    (two of HOAP-3's 24 library steps, L1-R3 and L4-R3, end in a failed restoration with them, and plan
    without)."""
    try:
        return solve(problem, rows, limits, x, options)
    except (SolverFailed, InfeasibleTask) as exc:
        if options.ipopt is None:
            raise
        progress(f"exchange round 1: IPOPT gave up with the cold-start options ({exc}); again without them")
        return solve(problem, rows, limits, x, replace(options, ipopt=None))


def exchange(
    problem: Problem,
    n: int = 13,
    margin: Margin = DEFAULT_MARGIN,
    x0: np.ndarray | None = None,
    max_rounds: int = 12,
    max_iter: int = 500,
    progress: Progress = quiet,
    accept: float = 0.5,
    warm: Motion | None = None,
) -> PlanResult:
    """Grid N (every row), then for each constraint whose certified bound over an interval is above
    −accept·margin of its range (at its maximiser), that constraint (only) at its maximiser instant;
    repeat until certified and no such bound is left (or no new instant). `warm`: a motion planned before
    (by this method, for this or a nearby task): its parameters start the solve and the constraint-instants
    it added (matched by constraint name; others are ignored) are there from the first round, with its final
    solve's multipliers. Every solve with multipliers to start from (all but a cold first round) starts one
    SQP step from there (`nlp.sqp_step`). From the task's first guess (no `x0`, no `warm`), round 1 runs
    with COLD_START's IPOPT options."""
    base, margin = grid_times(n), check_margin(margin)
    start = time.perf_counter()
    n_g = len(problem.infos)
    extra_tau, extra_row, previous = np.zeros(0), np.zeros(0, int), None
    if warm is not None:
        x0, extra_tau, extra_row, previous = _warm_start(problem, warm)
    first_guess = x0 is None  # the task's own first guess: round 1 starts with COLD_START's options
    x = problem.initial_guess() if first_guess else x0
    rounds: list[Round] = []
    for r in range(1, max_rounds + 1):
        rows = InstantRows.grid_and_extra(problem, base, extra_tau, extra_row)
        progress(f"exchange round {r}: optimising ({n} instants + {extra_tau.size} constraint-instants)")
        limits = instant_limits(margin, rows.tau, n_g)[rows.flat]
        previous_nlp = rounds[-1].nlp if rounds else previous
        cold = COLD_START if r == 1 and first_guess else None
        options = SolveOptions(
            max_iter, warm=r > 1 or warm is not None, previous=previous_nlp, predict=True, ipopt=cold
        )
        res = _solve(problem, rows, limits, x, options, progress)
        x = res.x
        cert = certify(problem, x, n - 1)
        new_tau, row = _near_binding(problem, x, cert, margin, accept, n - 1)
        fresh = _fresh(new_tau, row, extra_tau, extra_row)
        rounds.append(Round.of(res, cert, instants=int(rows.tau.size), added=len(fresh)))
        progress(f"exchange round {r}: cost {res.cost:.5g}, {cert.status}, +{len(fresh)} constraint-instants")
        if not fresh or (cert.certified and accept <= 0.5):
            break
        extra_tau = np.concatenate([extra_tau, [t for t, _ in fresh]])
        extra_row = np.concatenate([extra_row, [i for _, i in fresh]]).astype(int)
    last = rounds[-1].nlp
    return finish(
        problem,
        "exchange",
        cert,
        rounds,
        start,
        rows.size,
        margin,
        _solver_record(problem, n, extra_tau, extra_row, last),
    )


def _near_binding(
    problem: Problem, x: np.ndarray, cert: Certificate, margin: Margin, accept: float, k: int
) -> tuple[np.ndarray, np.ndarray]:
    """(instants τ ∈ [0, 1], row indices) of the constraints whose certified bound over one of the k
    intervals of `cert` is above −accept·margin of their range (the margin at their maximiser): each
    instant that row's local maximum next to its maximiser (`_peaks`)."""
    n_g = len(problem.infos)
    at = np.clip(np.nan_to_num(cert.at / x[-1]), 0.0, 1.0)  # (R, K) maximiser instants
    wanted = margin_at(margin, at.ravel(), n_g)[np.arange(at.size), np.repeat(np.arange(n_g), at.shape[1])]
    row, interval = np.nonzero(cert.upper > -accept * wanted.reshape(at.shape) * problem.scales[:, None])
    return _peaks(problem, x, at[row, interval], row, interval, k), row


def _solver_record(
    problem: Problem, n: int, extra_tau: np.ndarray, extra_row: np.ndarray, last: NLPResult
) -> dict:
    """The method's entry in the motion's `solver` record: grid size N, the constraint-instants added (τ
    normalised, constraint by name) and the final solve's multipliers (for a later warm start; None when
    IPOPT gave none)."""
    return {
        "grid": n,
        "added": [
            {"tau": float(t), "constraint": problem.infos[i].name} for t, i in zip(extra_tau, extra_row)
        ],
        "multipliers": {"rows": last.lam_g.tolist(), "bounds": last.lam_x.tolist()}
        if last.lam_g is not None
        else None,
    }


def _fresh(
    tau: np.ndarray, rows: np.ndarray, known_tau: np.ndarray, known_rows: np.ndarray, close: float = 1e-6
) -> list[tuple[float, int]]:
    """The (instant, row) pairs not within `close` (normalised time) of one already held for that row, nor
    of each other (a peak at a knot is found from both sides: one constraint, not two)."""
    out: list[tuple[float, int]] = []
    held = list(zip(known_tau, known_rows))
    for t, i in zip(tau, rows):
        if np.isfinite(t) and not any(j == i and abs(u - t) <= close for u, j in held):
            out.append((float(t), int(i)))
            held.append((t, i))
    return out


def _peaks(
    problem: Problem, x: np.ndarray, at: np.ndarray, rows: np.ndarray, intervals: np.ndarray, k: int
) -> np.ndarray:
    """The local maximum of each row next to its certificate's point `at` (normalised time; the best of the
    points its branch and bound evaluated), polished inside the smooth piece around it: its cover interval
    (of k) between the knots on either side. Instants where the rows peak, not on a dyadic grid: the same
    instants for parameters a rounding apart."""
    if at.size == 0:
        return at
    knots = problem.basis.breakpoints
    left = knots[np.clip(np.searchsorted(knots, at, side="left") - 1, 0, knots.size - 1)]
    right = knots[np.clip(np.searchsorted(knots, at, side="right"), 0, knots.size - 1)]
    lo, hi = np.maximum(intervals / k, left), np.minimum((intervals + 1) / k, right)
    ok = np.isfinite(at) & (lo < hi)
    out = at.copy()
    if np.any(ok):
        out[ok], _ = polish_maxima(problem, x, np.clip(at[ok], lo[ok], hi[ok]), lo[ok], hi[ok], rows[ok])
    return out


def _warm_start(
    problem: Problem, warm: Motion
) -> tuple[np.ndarray, np.ndarray, np.ndarray, NLPResult | None]:
    """(x0, instants τ ∈ [0, 1], row indices, its final solve's multipliers) from a motion planned before, its
    joints read by name. The multipliers (IPOPT's, in the final solve's row order: the grid's, then the added
    instants') start the first solve where the instants are the same: without them IPOPT leaves the
    optimum for another point of the (flat) optimal set, which may violate between the instants."""
    motion = warm.for_robot(problem.robot)
    x0 = motion.parameters
    if x0.shape != problem.initial_guess().shape or motion.support != problem.task.support:
        raise InvalidInput(
            f"the warm-start motion ({motion.support} support, {x0.size} parameters) does not "
            f"fit this problem ({problem.task.support} support, "
            f"{problem.initial_guess().size} parameters)"
        )
    rows = {info.name: k for k, info in enumerate(problem.infos)}
    solver = motion.solver or {}
    added = [
        (float(a["tau"]), rows[a["constraint"]])
        for a in solver.get("added", [])
        if a.get("constraint") in rows and 0.0 <= float(a.get("tau", -1.0)) <= 1.0
    ]
    multipliers = solver.get("multipliers") or {}
    previous = None
    if len(multipliers.get("bounds", [])) == x0.size:  # (only exchange records them)
        rows_lam, bounds_lam = (np.array(multipliers.get(k, []), float) for k in ("rows", "bounds"))
        previous = NLPResult(x0, float("nan"), "", 0, 0.0, 0.0, 0, rows_lam, bounds_lam)
    return x0, np.array([t for t, _ in added]), np.array([r for _, r in added], int), previous
