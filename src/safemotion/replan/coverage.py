"""A certified coverage map of an atlas: which box re-plans every ball position of a rectangle.

The rectangle of ball positions (x ahead of the support toe, impact height h; m) is cut into square
cells (default 0.5 mm). A cell is *covered* by a box when the re-planner meets its four corners inside
that box (contact point within `POSITION_TOLERANCE` of each corner's target) and, for every ball
position of the cell, some parameter vector of the box is proven to put the contact point within
`COVERAGE_TOLERANCE` of its target. The proof: with X₁…X₄ the corners' solutions, X(w) = Σ φ_k(w) X_k
(φ bilinear, w ∈ [0, 1]²) lies in the box (a box is convex), and the error

    e(w) = contact(X(w)) − target(x(w), h(w)),   (x, h)(w) the cell's point at w,

is bounded by the mean-value form |e_c(w)| ≤ |e_c(½, ½)| + ½ Σ_k max_{[0,1]²} |∂e_c/∂w_k|, both terms
from the interval tape of (e, ∂e/∂w) (outward rounded, docs/DESIGN.md decision 2) — a proof for every point of
the cell, not a sample. The contact point at T/2 depends on X only through the joint angles
q(T/2) = P b(½), linear in X, so q(w) is the same bilinear blend of the corners' q (taken in floats: their
rounding, ~10⁻¹⁶ rad, moves the contact point by ~10⁻¹⁷ m, far inside the margin to the tolerance).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import casadi as ca
import numpy as np

from safemotion.errors import InvalidInput
from safemotion.interval.tape import IntervalTape

GRID_STEP = 0.0005  # m, side of a cell
COVERAGE_TOLERANCE = 1e-4  # m: every ball position of a covered cell is met this closely by some X of its box
SPLITS = 8  # per side of a cell: the mean-value form on 16 squares
SEARCH_RADIUS = (0.012, 0.008)  # m (x, h): boxes whose centre is farther from a cell are not tried for it


def grid(lo: float, hi: float, step: float = GRID_STEP) -> np.ndarray:
    """Cell corners from lo to hi (m), `step` apart, hi included (the last cell may be shorter)."""
    if not (math.isfinite(lo) and math.isfinite(hi) and hi > lo and step > 0):
        raise InvalidInput(
            f"a coverage range must be finite with hi > lo and a positive step, got [{lo}, {hi}], {step}"
        )
    n = int(math.ceil((hi - lo) / step - 1e-9))
    out = np.minimum(lo + step * np.arange(n + 1), hi)
    out[-1] = hi
    return out


CORNERS = ((0, 0), (0, 1), (1, 0), (1, 1))  # (h, x) index offsets of a cell's corners, in `blend`'s order


def blend(corners, w0, w1):
    """The bilinear blend Σ φ_k c_k of a cell's corner values c₀ (x₀, h₀), c₁ (x₁, h₀), c₂ (x₀, h₁),
    c₃ (x₁, h₁) at w ∈ [0, 1]², written around c₀ so that intervals of w give intervals as narrow as the
    cell (NumPy or CasADi values alike)."""
    c0, c1, c2, c3 = corners
    return c0 + w0 * (c1 - c0) + w1 * (c2 - c0) + w0 * w1 * (c3 - c2 - c1 + c0)


@dataclass
class CoverageMap:
    """Cells of `x` × `h` corners; `box[i, j]` the atlas entry covering cell (h_i…h_i+1, x_j…x_j+1), −1 if
    none; `bound[i, j]` the proven upper bound (m) of the contact error over the cell (inf if none)."""

    x: np.ndarray  # (n_x + 1,) m
    h: np.ndarray  # (n_h + 1,) m
    box: np.ndarray  # (n_h, n_x) int
    bound: np.ndarray  # (n_h, n_x) m
    tolerance: float = COVERAGE_TOLERANCE

    @property
    def covered(self) -> np.ndarray:
        return (self.box >= 0) & (self.bound <= self.tolerance)

    @property
    def complete(self) -> bool:
        return bool(self.covered.all())

    def cell(self, x: float, h: float) -> tuple[int, int] | None:
        """(i, j) of the cell holding (x, h), or None outside the rectangle."""
        if not (self.x[0] <= x <= self.x[-1] and self.h[0] <= h <= self.h[-1]):
            return None
        j = min(int(np.searchsorted(self.x, x, side="right")) - 1, self.x.size - 2)
        i = min(int(np.searchsorted(self.h, h, side="right")) - 1, self.h.size - 2)
        return i, j

    def box_for(self, x: float, h: float) -> int | None:
        """The entry whose box is proven to re-plan (x, h), or None."""
        c = self.cell(x, h)
        return int(self.box[c]) if c is not None and self.covered[c] else None

    def summary(self) -> dict:
        cov = self.covered
        return {
            "x_range_m": [float(self.x[0]), float(self.x[-1])],
            "h_range_m": [float(self.h[0]), float(self.h[-1])],
            "cells": int(cov.size),
            "covered_cells": int(cov.sum()),
            "complete": self.complete,
            "tolerance_m": self.tolerance,
            "worst_bound_m": float(self.bound[cov].max()) if cov.any() else None,
            "boxes_used": int(np.unique(self.box[cov]).size),
        }

    def to_dict(self) -> dict:
        return {
            "x_m": self.x.tolist(),
            "h_m": self.h.tolist(),
            "box": self.box.tolist(),
            "bound_m": [[b if math.isfinite(b) else None for b in row] for row in self.bound.tolist()],
            "tolerance_m": self.tolerance,
            "summary": self.summary(),
        }

    @staticmethod
    def from_dict(d: dict) -> "CoverageMap":
        bound = np.array([[np.inf if b is None else b for b in row] for row in d["bound_m"]], float)
        return CoverageMap(
            np.array(d["x_m"], float),
            np.array(d["h_m"], float),
            np.array(d["box"], int),
            bound,
            float(d.get("tolerance_m", COVERAGE_TOLERANCE)),
        )


class CellProver:
    """The interval tape of (e, ∂e/∂w) over a cell (module docstring), vectorised over cells."""

    def __init__(self, replanner):
        robot, support = replanner.robot, replanner.atlas.support
        n_q = len(robot.leg_joints)
        w, corners, xh = ca.SX.sym("w", 2), ca.SX.sym("q_corners", 4 * n_q), ca.SX.sym("xh", 4)
        q = blend([corners[k * n_q : (k + 1) * n_q] for k in range(4)], w[0], w[1])
        x, h = xh[0] + w[0] * (xh[1] - xh[0]), xh[2] + w[1] * (xh[3] - xh[2])
        r = replanner.ball_diameter / 2
        toe = robot.soles[support]["x"][1]
        _, reference = replanner.target(0.0, r)  # h = r: the ball's equator, target x = toe + 0 + r − r
        target = ca.vertcat(toe + x + r - ca.sqrt(r * r - (h - r) ** 2), reference[1], h)
        e = replanner.contact_position(q) - target
        self.tape = IntervalTape.of(ca.Function("cell_error", [w, corners, xh], [e, ca.jacobian(e, w)]))

    def bounds(self, q_corners: np.ndarray, xh: np.ndarray, splits: int = SPLITS) -> np.ndarray:
        """(N,) upper bounds (m) of ‖e‖ over each cell; q_corners (N, 4, n_q) rad, xh (N, 4) = x₀, x₁, h₀, h₁.
        The cell's [0, 1]² is split into `splits`² squares, each bounded by its own mean-value form."""
        n = len(q_corners)
        qc = np.repeat(np.asarray(q_corners, float).reshape(n, -1), splits * splits, axis=0).T
        xh = np.repeat(np.asarray(xh, float), splits * splits, axis=0).T
        k = np.arange(splits)
        a, b = (g.ravel() for g in np.meshgrid(k, k, indexing="ij"))
        lo = np.tile(np.stack([a, b]) / splits, n)
        hi = np.tile(np.stack([a + 1, b + 1]) / splits, n)
        (e_lo, e_hi), _ = self.tape((lo + hi) / 2, qc, xh)  # the squares' centres (exact: dyadic)
        _, (j_lo, j_hi) = self.tape((lo, hi), qc, xh)
        value = np.maximum(np.abs(e_lo), np.abs(e_hi))  # (3, N·s²)
        slope = np.maximum(np.abs(j_lo), np.abs(j_hi)).reshape(
            2, 3, -1
        )  # column-major 3 × 2: w₀ rows, w₁ rows
        per_axis = value + (slope[0] + slope[1]) / (2 * splits)
        norm = np.sqrt((per_axis**2).sum(axis=0)).reshape(n, -1).max(axis=1)
        return np.nextafter(norm * (1 + 1e-12), np.inf)  # covers the rounding of these few float operations


def coverage_map(
    replanner,
    x_range: tuple[float, float],
    h_range: tuple[float, float],
    step: float = GRID_STEP,
    hint: CoverageMap | None = None,
    progress: Callable[[float], None] = lambda _: None,
) -> CoverageMap:
    """The certified coverage map of `replanner.atlas` over the rectangle (module docstring). `hint`: a
    previous map of the same grid, whose box per cell is tried first (re-proving a stored map)."""
    xs, hs = grid(*x_range, step), grid(*h_range, step)
    entries = replanner.atlas.entries
    centres = np.array([[e.x_m, e.h_m] for e in entries]) if entries else np.zeros((0, 2))
    corners = _CornerSolutions(replanner, xs, hs)
    n_h, n_x = hs.size - 1, xs.size - 1
    box = np.full((n_h, n_x), -1)
    q_cells, xh_cells, where, orders = [], [], [], {}
    for i in range(n_h):
        previous = None
        for j in range(n_x):
            order = _box_order(i, j, xs, hs, centres, box, previous, hint, len(entries))
            orders[i, j] = order
            for e in order:
                qs = corners.of_cell(i, j, e)
                if all(q is not None for q in qs):
                    box[i, j], previous = e, e
                    q_cells.append(np.stack(qs))
                    xh_cells.append([xs[j], xs[j + 1], hs[i], hs[i + 1]])
                    where.append((i, j))
                    break
        progress((i + 1) / n_h)
    bound = np.full((n_h, n_x), np.inf)
    prover = CellProver(replanner)
    if where:
        bound[tuple(np.array(where).T)] = prover.bounds(np.array(q_cells), np.array(xh_cells))
    _prove_left_cells(prover, corners, orders, box, bound)
    return CoverageMap(xs, hs, box, bound)


class _CornerSolutions:
    """The joint angles X reaching the ball at each grid corner (i: index in hs, j: in xs, m) from the atlas
    entry e's box (None when the solve does not meet it within the replanner's position tolerance), each
    solved once."""

    def __init__(self, replanner, xs: np.ndarray, hs: np.ndarray):
        self.replanner, self.xs, self.hs = replanner, xs, hs
        self.entries = replanner.atlas.entries
        self.velocity = np.array([replanner.atlas.speed, 0.0, 0.0])
        self.solved: dict = {}

    def reach(self, i: int, j: int, e: int) -> np.ndarray | None:
        """X at corner (i, j) from entry e's box, or None."""
        key = (i, j, e)
        if key not in self.solved:
            replanner = self.replanner
            _, target = replanner.target(float(self.xs[j]), float(self.hs[i]))
            x, err, _, _ = replanner.solve_in(self.entries[e], target, self.velocity)
            self.solved[key] = replanner.joint_angles(x) if err <= replanner.position_tolerance else None
        return self.solved[key]

    def of_cell(self, i: int, j: int, e: int) -> list[np.ndarray | None]:
        """`reach` at the four corners of cell (i, j), in the order of CORNERS."""
        return [self.reach(i + a, j + b, e) for a, b in CORNERS]


def _box_order(
    i: int,
    j: int,
    xs: np.ndarray,
    hs: np.ndarray,
    centres: np.ndarray,
    box: np.ndarray,
    previous: int | None,
    hint: CoverageMap | None,
    n_entries: int,
) -> list[int]:
    """The atlas entries to try for cell (i, j), each once, in order: the `hint` map's box for it, the box
    of the cell before it in its row (`previous`), the box of the cell at i − 1, then every entry whose
    centre (x, h; m, `centres`) is within SEARCH_RADIUS of the cell's centre, nearest first."""
    cx, ch = (xs[j] + xs[j + 1]) / 2, (hs[i] + hs[i + 1]) / 2
    near = np.flatnonzero(
        (np.abs(centres[:, 0] - cx) <= SEARCH_RADIUS[0]) & (np.abs(centres[:, 1] - ch) <= SEARCH_RADIUS[1])
    )
    near = near[np.argsort((centres[near, 0] - cx) ** 2 + (centres[near, 1] - ch) ** 2)].tolist()
    first = (
        [int(hint.box[i, j])]
        if hint is not None and hint.box.shape == box.shape and 0 <= hint.box[i, j] < n_entries
        else []
    )
    above = [int(box[i - 1, j])] if i > 0 and box[i - 1, j] >= 0 else []
    return list(dict.fromkeys(first + ([previous] if previous is not None else []) + above + near))


def _prove_left_cells(
    prover: CellProver, corners: _CornerSolutions, orders: dict, box: np.ndarray, bound: np.ndarray
) -> None:
    """The cells whose bound (m) is still above COVERAGE_TOLERANCE: every candidate box (`orders`) again,
    each proven on its own with finer squares; `box` and `bound` updated in place with the best, stopping at
    the first within the tolerance."""
    xs, hs = corners.xs, corners.hs
    for i, j in np.argwhere(bound > COVERAGE_TOLERANCE):
        xh = np.array([[xs[j], xs[j + 1], hs[i], hs[i + 1]]])
        for e in orders[i, j]:
            qs = corners.of_cell(i, j, e)
            if any(q is None for q in qs):
                continue
            b = float(prover.bounds(np.array([qs]), xh, splits=3 * SPLITS)[0])
            if b < bound[i, j]:
                box[i, j], bound[i, j] = e, b
            if b <= COVERAGE_TOLERANCE:
                break
