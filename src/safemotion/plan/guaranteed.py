"""`guaranteed(problem, K)`: interval suprema over K intervals handed to the optimiser (thesis §4.5)."""

from __future__ import annotations

import time

import numpy as np

from safemotion.errors import InvalidInput
from safemotion.plan.grid import coarse_start
from safemotion.plan.margins import DEFAULT_MARGIN, check_margin
from safemotion.plan.problem import Problem
from safemotion.plan.result import PlanResult, Progress, Round, certify, finish, quiet
from safemotion.plan.rows import polish_maxima, row_values
from safemotion.plan.solve import SolveOptions, solve


class SupremumRows:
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
    SLACK = 1e-7  # of each range: a branch-and-bound point above the polished maxima by more is missed
    MAX_START_BOXES = 6000  # a cover grown finer than this (iterates far apart) is not reused

    def __init__(self, problem: Problem, intervals: int, tightness: float, progress: Progress = quiet):
        self.problem, self.intervals, self.tightness, self.progress = problem, intervals, tightness, progress
        self.seconds, self.fallbacks, self.evaluations, self._key, self._grads = 0.0, 0, 0, None, None
        self._partition = ()  # the last branch and bound's final boxes: the next one starts from them
        k, knots = intervals, problem.basis.breakpoints
        grids = [
            np.unique(
                np.concatenate(
                    [
                        np.linspace(j / k, (j + 1) / k, self.GRID + 1),
                        knots[(knots > j / k) & (knots < (j + 1) / k)],
                    ]
                )
            )
            for j in range(k)
        ]
        grids = [g[np.r_[True, np.diff(g) > 1e-9]] for g in grids]  # a knot on a grid point counts once
        width = max(g.size for g in grids)
        self._grid = np.full((k, width), np.nan)  # (K, G) τ, NaN-padded
        for j, g in enumerate(grids):
            self._grid[j, : g.size] = g

    @property
    def size(self) -> int:
        """K·R rows, interval-major (k·R + i)."""
        return self.intervals * len(self.problem.infos)

    def pattern(self) -> np.ndarray:
        """(K·R, n_x) bool: the structural nonzeros of the suprema's Jacobian — what a row can depend on
        anywhere in its interval (the union over the interval's grid points and knots: every B-spline
        nonzero somewhere in the interval is nonzero at one of them)."""
        k, n_r = self.intervals, len(self.problem.infos)
        flat = self._grid.ravel()
        ok = np.isfinite(flat)
        per_point = np.zeros((flat.size, n_r, self.problem.n_x), bool)
        per_point[ok] = self.problem.continuous.pattern(flat[ok])
        return per_point.reshape(k, -1, n_r, self.problem.n_x).any(axis=1).reshape(k * n_r, self.problem.n_x)

    def _g(self, x: np.ndarray, tau: np.ndarray, rows: np.ndarray) -> np.ndarray:
        return row_values(self.problem, x, tau, rows)

    def _polish(
        self, x: np.ndarray, tau: np.ndarray, lo: np.ndarray, hi: np.ndarray, rows: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Newton steps on g_rows(X, ·) inside [lo, hi] from τ (`polish_maxima`); whether each is interior."""
        tau, g = polish_maxima(self.problem, x, tau, lo, hi, rows, self.STEP)
        return tau, g, (tau > lo + 2 * self.STEP) & (tau < hi - 2 * self.STEP)

    def _candidates(
        self, x: np.ndarray, bb_tau: np.ndarray, bb_value: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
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
            best = (
                (t, g, inner)
                if best is None
                else tuple(np.where(g > best[1], new, old) for new, old in zip((t, g, inner), best))
            )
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

    def _bounds(self, x: np.ndarray) -> np.ndarray:
        key = x.tobytes()
        if key != self._key:
            start = time.perf_counter()
            cert = self.problem.certifier.certify(
                self.problem.motion(x),
                intervals=self.intervals,
                tightness=self.tightness,
                decide=False,
                cover=self._partition,
            )
            self._partition = cert.partition if cert.partition[0].size <= self.MAX_START_BOXES else ()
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
                self.progress(
                    f"guaranteed: {self.evaluations} evaluations of the suprema "
                    f"({self.seconds:.0f} s of interval analysis), T = {x[-1]:.5g} s, "
                    f"worst row {self._value.max():+.2e}"
                )
        return self._value

    def _candidate_gradients(self, x: np.ndarray) -> np.ndarray:
        """∂(g/scale)/∂X at every candidate (C, n_x), for the X of the last `_bounds` (cached)."""
        if self._grads is None:
            group, tau, _, _, _ = self._c
            rows = group % len(self.problem.infos)
            scales = self.problem.scales[rows, None]
            self._grads = self.problem.continuous.pair_gradients(x, tau, rows) / scales
        return self._grads

    def __call__(self, x: np.ndarray, gradient: bool) -> tuple[np.ndarray, np.ndarray | None]:
        value = self._bounds(x).copy()
        if not gradient:
            return value, None
        _, _, _, w, starts = self._c
        return value, np.add.reduceat(w[:, None] * self._candidate_gradients(x), starts, axis=0)

    def hessian(self, x: np.ndarray, lam_rows: np.ndarray) -> np.ndarray:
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
            g_xt = (
                problem.continuous.pair_gradients(x, t + h, rs)
                - problem.continuous.pair_gradients(x, t - h, rs)
            ) / (2 * h)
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


def guaranteed(
    problem: Problem,
    intervals: int = 48,
    margin: float = DEFAULT_MARGIN,
    x0: np.ndarray | None = None,
    max_iter: int = 150,
    progress: Progress = quiet,
) -> PlanResult:
    """Thesis §4.5: the optimiser sees the suprema of every continuous constraint over K intervals,
    each evaluation an interval branch and bound (to a quarter of the margin), as smooth rows
    (`SupremumRows`). Starts from the COARSE-grid optimum (counted in the result).

    K = 48 by default. Measured on the HOAP-3 step (duration): K = 12, 24, 36, 48 converge (68, 53, 60,
    60 iterations after the start point, 1–1.5 min); K = 6 (the thesis's) stalls, IPOPT's barrier
    parameter stuck near 1e-4 at T ≈ 0.155 s (150 iterations, 4.5 min): with long intervals a row often
    holds two separated maxima (e.g. a torque peaking at both ends of its interval, at two knots), and
    even the smoothed supremum is nearly kinked wherever they trade places."""
    margin = check_margin(margin)
    if not isinstance(margin, float):
        raise InvalidInput("the guaranteed method takes one margin (a number), not a profile")
    if not isinstance(intervals, (int, np.integer)) or intervals < 1:
        raise InvalidInput(f"intervals K must be an integer ≥ 1, got {intervals!r}")
    if margin <= 0:
        raise InvalidInput(
            "the guaranteed method needs a margin > 0 (the bisection tolerance is a quarter of it)"
        )
    start = time.perf_counter()
    rounds = [coarse_start(problem, margin, max_iter, progress, "guaranteed")] if x0 is None else []
    x0 = rounds[0].nlp.x if rounds else x0
    progress(f"guaranteed: optimising on interval suprema over {intervals} intervals")
    sup = SupremumRows(problem, intervals, margin / 4, progress)
    res = solve(problem, sup, np.full(sup.size, -margin), x0, SolveOptions(max_iter, warm=True))
    cert = certify(problem, res.x, intervals)
    rounds.append(Round.of(res, cert, intervals=intervals, interval_analysis_s=sup.seconds))
    progress(f"guaranteed: cost {res.cost:.5g}, {cert.status}")
    return finish(
        problem,
        "guaranteed",
        cert,
        rounds,
        start,
        sup.size,
        margin,
        {"intervals": intervals, "tightness": margin / 4},
    )
