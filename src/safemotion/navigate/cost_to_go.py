"""A free-space cost-to-go table for A*: a rigorous lower bound of the cheapest step sequence that brings
the loaded sole origin within `tol` of the goal, for every goal position (in the loaded sole frame) on a
grid and every posture.

The state the search sees is g = the goal in the loaded sole frame and the posture n; a move m from n
(its landing (tx, ty, φ) in the support sole frame) takes g to R(−φ)(g − t) in posture end(m). The true
cost-to-go C satisfies C(g, n) = 0 if |g| ≤ tol, else min_m cost(m) + C(R(−φ)(g − t), end(m)).

Cells: cell (i, j) holds every g in a δ × δ square. L(cell, n) is a lower bound of C over the whole cell:
value iteration from L = 0 with L(cell) ← min_m cost(m) + min of L(end(m)) over the cells that the cell's
image under the move touches (the image is the same square turned by φ: it lies in the 3 × 3 block of
cells around the cell holding its centre's image — the `minimum_filter` below). Cells touching the
tolerance disc stay 0; images leaving the grid take `outside` (an admissible bound supplied by the
caller, evaluated at the image centre's distance less the cell's half diagonal). Each iterate is a lower
bound (the update is monotone and L = 0 is one), and at the fixed point L is consistent: for any g in a
cell and any move, L(cell) ≤ cost(m) + L(cell of its image). So A* with max(L, other consistent bounds)
stays optimal. The price of the cells: each step may "gain" up to ≈ 1.2 δ, so L ≈ C·(1 − 1.2δ/step).
"""

from __future__ import annotations

import hashlib
import json
import math
import warnings
import zipfile
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import minimum_filter

from safemotion.atomic import atomic_path

CELL_M = 0.005
EXTENT_M = 1.6
VERSION = 1  # of the construction: part of the cache key


@dataclass(frozen=True)
class CostToGo:
    """L[n] (N, N) lower bounds on a grid of goal positions (loaded sole frame) from −extent to +extent."""

    table: dict[str, np.ndarray]
    cell_m: float
    extent_m: float
    iterations: int

    def lookup(self, gx: float, gy: float, posture: str) -> float:
        """The bound at one goal position (loaded sole frame, m); 0 outside the grid (the caller's own
        bound applies there)."""
        i = int(math.floor((gx + self.extent_m) / self.cell_m))
        j = int(math.floor((gy + self.extent_m) / self.cell_m))
        t = self.table[posture]
        if 0 <= i < t.shape[0] and 0 <= j < t.shape[1]:
            return float(t[i, j])
        return 0.0


def build(
    moves: dict[str, list],
    tol: float,
    outside,
    cell_m: float = CELL_M,
    extent_m: float = EXTENT_M,
    max_iterations: int = 2000,
) -> CostToGo:
    """`moves[n]`: the moves from posture n (`.placement` (x, y, yaw), `.cost`, `.end`); `outside(d, n)`:
    a consistent admissible bound for a goal at distance ≥ d from the loaded sole in posture n
    (vectorised over d)."""
    n_cells = int(round(2 * extent_m / cell_m))
    centres = -extent_m + cell_m * (np.arange(n_cells) + 0.5)
    gx, gy = np.meshgrid(centres, centres, indexing="ij")
    half_diagonal = cell_m * math.sqrt(0.5)
    goal_cells = np.hypot(gx, gy) - half_diagonal <= tol  # cells touching the tolerance disc
    postures = sorted(set(moves) | {m.end for ms in moves.values() for m in ms})
    table = {n: np.zeros((n_cells, n_cells)) for n in postures}
    images = {}
    for n, ms in moves.items():
        for k, m in enumerate(ms):
            tx, ty, phi = m.placement
            c, s = math.cos(phi), math.sin(phi)
            ux, uy = c * (gx - tx) + s * (gy - ty), -s * (gx - tx) + c * (gy - ty)  # R(−φ)(g − t)
            i = np.floor((ux + extent_m) / cell_m).astype(int)
            j = np.floor((uy + extent_m) / cell_m).astype(int)
            inside = (i >= 1) & (i < n_cells - 1) & (j >= 1) & (j < n_cells - 1)
            far = outside(np.maximum(np.hypot(ux, uy) - half_diagonal, 0.0), m.end)
            images[n, k] = (np.where(inside, i, 0), np.where(inside, j, 0), inside, far)
    for iteration in range(1, max_iterations + 1):
        lows = {n: minimum_filter(t, size=3, mode="nearest") for n, t in table.items()}
        changed = False
        for n, ms in moves.items():
            best = np.full((n_cells, n_cells), np.inf)
            for k, m in enumerate(ms):
                i, j, inside, far = images[n, k]
                best = np.minimum(best, m.cost + np.where(inside, lows[m.end][i, j], far))
            best[goal_cells] = 0.0
            new = np.maximum(table[n], best)  # monotone from below: never lower a proven bound
            if np.any(new > table[n] + 1e-12):
                changed = True
            table[n] = new
        if not changed:
            return CostToGo(table, cell_m, extent_m, iteration)
    raise RuntimeError(f"cost-to-go did not converge in {max_iterations} iterations")


def cached(
    moves: dict[str, list],
    tol: float,
    outside,
    outside_key: list,
    cell_m: float = CELL_M,
    extent_m: float = EXTENT_M,
) -> CostToGo:
    """`build`, stored on disk (float32 rounded down: still lower bounds) under a hash of everything it
    depends on: the moves' placements, costs and end postures, the tolerance, the grid and `outside_key`
    (the numbers `outside` is made of)."""
    from safemotion.model.compiled import CacheWarning, cache_dir

    spec = {
        "version": VERSION,
        "tol": tol,
        "cell": cell_m,
        "extent": extent_m,
        "outside": outside_key,
        "moves": {
            n: [[list(map(float, m.placement)), float(m.cost), m.end] for m in ms]
            for n, ms in sorted(moves.items())
        },
    }
    digest = hashlib.sha256(json.dumps(spec, sort_keys=True).encode()).hexdigest()[:20]
    path = cache_dir() / "cost_to_go" / f"{digest}.npz"
    if path.exists():
        try:
            with np.load(path) as data:
                tables = {k[2:]: data[k].astype(float) for k in data.files if k.startswith("t_")}
                if set(tables) != set(moves):
                    raise ValueError(f"tables for {sorted(tables)}, expected {sorted(moves)}")
                return CostToGo(tables, cell_m, extent_m, int(data["iterations"]))
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:  # truncated, foreign
            warnings.warn(
                f"cost-to-go cache entry {path} could not be loaded ({exc}); rebuilding it",
                CacheWarning,
                stacklevel=2,
            )
    result = build(moves, tol, outside, cell_m, extent_m)
    down = {
        f"t_{n}": np.nextafter(t.astype(np.float32), np.float32(-np.inf)).clip(min=0)
        for n, t in result.table.items()
    }
    with atomic_path(path) as tmp:  # a unique name: two cold processes may build the same table at once
        np.savez_compressed(tmp, iterations=result.iterations, **down)
    return result
