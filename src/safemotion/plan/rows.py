"""Which constraint rows the optimiser sees, at which instants (τ = t/T, fractions of the duration): the
task's conditions, the continuous rows g/scale at instants, the rows IPOPT is handed, the rows' local
maxima."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from safemotion.errors import InvalidInput
from safemotion.plan.problem import Problem


def grid_times(n: int) -> np.ndarray:
    """N instants τ_k = k/(N−1), ends included (fractions of T)."""
    if not isinstance(n, (int, np.integer)) or n < 2:
        raise InvalidInput(f"grid size N must be an integer ≥ 2, got {n!r}")
    return np.linspace(0.0, 1.0, int(n))


class ContinuousRows(Protocol):
    """Rows for the continuous constraints g/scale ≤ limit (`InstantRows`, `guaranteed.SupremumRows`)."""

    @property
    def size(self) -> int: ...

    def __call__(self, x: np.ndarray, gradient: bool) -> tuple[np.ndarray, np.ndarray | None]: ...

    def pattern(self) -> np.ndarray: ...

    def hessian(self, x: np.ndarray, lam_rows: np.ndarray) -> np.ndarray: ...


class Conditions:
    """The task's conditions (and q(T) = q(0) when periodic) as NLP rows with their bounds (SI units)."""

    def __init__(self, problem: Problem):
        self.problem = problem
        n_j, ns = len(problem.robot.leg_joints), problem.basis.n_coefficients
        # q(T) − q(0) = 0, linear
        self.periodic = np.zeros((n_j if problem.task.periodic else 0, problem.n_x))
        for j in range(self.periodic.shape[0]):
            self.periodic[j, j * ns], self.periodic[j, j * ns + ns - 1] = -1.0, 1.0
        zeros = np.zeros(self.periodic.shape[0])
        self.lower = np.concatenate([zeros] + [c.lower for c in problem.task.conditions])
        self.upper = np.concatenate([zeros] + [c.upper for c in problem.task.conditions])

    @property
    def size(self) -> int:
        return self.lower.size

    def hessian(self, x: np.ndarray, lam: np.ndarray) -> np.ndarray:
        out, start = np.zeros((x.size, x.size)), self.periodic.shape[0]
        for cond, rows in zip(self.problem.task.conditions, self.problem.conditions):
            out += rows.hessian(x, np.array([cond.tau]), lam[None, start : start + cond.size])
            start += cond.size
        return out

    def __call__(self, x: np.ndarray, gradient: bool) -> tuple[np.ndarray, np.ndarray | None]:
        values, jacs = [self.periodic @ x], [self.periodic]
        for cond, rows in zip(self.problem.task.conditions, self.problem.conditions):
            v, j = rows(x, np.array([cond.tau]), gradient)
            values.append(v[0])
            jacs.append(None if j is None else j[0])
        return np.concatenate(values), (np.concatenate(jacs) if gradient else None)


class InstantRows:
    """Continuous rows g/scale at the instants τ, flattened instant-major (k·R + i); with `mask` (N, R)
    only the rows marked at each instant. Exact Hessian."""

    def __init__(self, problem: Problem, tau: np.ndarray, mask: np.ndarray | None = None):
        self.problem, self.tau = problem, np.asarray(tau, float)
        self.mask = np.ones((self.tau.size, len(problem.infos)), bool) if mask is None else mask
        self.flat = np.flatnonzero(self.mask.ravel())

    @staticmethod
    def grid_and_extra(
        problem: Problem, grid: np.ndarray, tau: np.ndarray, rows: np.ndarray
    ) -> "InstantRows":
        """Every row at the instants `grid`, then row rows[c] alone at instant tau[c] (the exchange
        method's rows)."""
        instants = np.concatenate([grid, tau])
        mask = np.zeros((instants.size, len(problem.infos)), bool)
        mask[: grid.size] = True
        mask[grid.size + np.arange(tau.size), rows] = True
        return InstantRows(problem, instants, mask)

    @property
    def size(self) -> int:
        return self.flat.size

    def subset(self, keep: np.ndarray) -> "InstantRows":
        """The same instants, only the rows self.flat[keep]."""
        mask = np.zeros(self.mask.size, bool)
        mask[self.flat[keep]] = True
        return InstantRows(self.problem, self.tau, mask.reshape(self.mask.shape))

    def __call__(self, x: np.ndarray, gradient: bool) -> tuple[np.ndarray, np.ndarray | None]:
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

    def hessian(self, x: np.ndarray, lam_rows: np.ndarray) -> np.ndarray:
        """∇² Σ λ_kr g_r(τ_k)/scale_r for the multipliers of the rows handed over."""
        w = np.zeros(self.mask.size)
        w[self.flat] = lam_rows
        weights = w.reshape(self.tau.size, -1) / self.problem.scales[None, :]
        return self.problem.continuous.hessian(x, self.tau, weights)


def ipopt_rows(
    problem: Problem, rows: ContinuousRows, upper: np.ndarray
) -> tuple[ContinuousRows, np.ndarray, np.ndarray, np.ndarray]:
    """The rows handed to IPOPT: (rows to evaluate, indices of the handed ones among them, their lower and
    upper limits), for `rows` ≤ `upper`.

    Rows of kind "q" are left out: the coefficient bounds imply them for all t (convex hull). Rows at
    instants (not suprema) that are the two sides of one bound at one instant (dq_max/dq_min, ...) go
    to IPOPT as one two-sided row, −w − upper_min ≤ g_max/scale ≤ upper_max (w = 2·limit/scale, 1 without
    headroom): the same NLP with ~40 % fewer rows; and only those rows are evaluated (their chain rule is
    most of the work). (Handing IPOPT only the near-active rows was tried: slower here, restarts land in
    other local optima.)
    """
    kinds = np.array([c.kind for c in problem.infos])
    n_g = kinds.size
    at_instants = isinstance(rows, InstantRows)
    flat = rows.flat if at_instants else np.arange(rows.size)
    idx = np.flatnonzero(kinds[flat % n_g] != "q")
    lower = np.full(idx.size, -np.inf)
    if not at_instants:
        return rows, idx, lower, upper[idx]
    twins, width = problem.twins  # flat is increasing: find each max row's mirror at the same instant
    twin = twins[flat[idx] % n_g]
    partner = np.where(twin >= 0, flat[idx] - flat[idx] % n_g + twin, -1)
    where = np.clip(np.searchsorted(flat[idx], partner), 0, idx.size - 1)
    paired = (twin >= 0) & (flat[idx][where] == partner)
    lower[paired] = -width[flat[idx][paired] % n_g] - upper[idx[where[paired]]]
    keep = np.ones(idx.size, bool)
    keep[where[paired]] = False
    idx, lower = idx[keep], lower[keep]
    return rows.subset(idx), np.arange(idx.size), lower, upper[idx]


def row_values(problem: Problem, x: np.ndarray, tau: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """g_rows[c](X, τ_c)/scale for paired arrays of normalised instants τ and row indices."""
    unique, index = np.unique(tau, return_inverse=True)
    values, _ = problem.continuous(x, unique, False)
    return values[index, rows] / problem.scales[rows]


def polish_maxima(
    problem: Problem,
    x: np.ndarray,
    tau: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    rows: np.ndarray,
    step: float = 1e-5,
) -> tuple[np.ndarray, np.ndarray]:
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
