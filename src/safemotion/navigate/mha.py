"""Footstep search that sees obstacles and keeps a bound: shared multi-heuristic A* (SMHA*, Aine et al.,
"Multi-Heuristic A*", IJRR 2016) over the same states and costs as `footsteps.astar`.

Two queues: the *anchor* keyed by g + w₁·h₀, h₀ the consistent admissible heuristic of `astar` (analytic
bound and free-space cost-to-go table), and a *guide* keyed by g + w₁·h₁, where h₁ = h₀ + c·(detour): c the
cheapest cost per metre, the detour the extra length of the shortest way to the goal of a disc as wide as
the robot's stance around the inflated obstacles (a grid geodesic, `Detour`) over the straight line. h₁ is
not admissible — it only steers: the guide queue is expanded while its best key is within w₂ × the
anchor's, otherwise the anchor is. The returned sequence costs at most w₁·w₂ × the cheapest (the SMHA*
theorem; the anchor's consistency is what it needs), and both queues share g and expansions.
"""

from __future__ import annotations

import heapq
import math
import time

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from safemotion.errors import InfeasibleTask, InvalidInput
from safemotion.navigate.footsteps import (DEFAULT_EXPANSIONS, Obstacles, Plan, StepSet, goal_check, state_key, unwind, admissible_heuristic,
                                           compose_one, start_state, valid_moves)
from safemotion.navigate.scene import Scene

DETOUR_CELL_M = 0.05
GUIDE_FACTOR = 4 / 3  # w₂ of the command line's `--method mha` (w₁ = the bound / w₂)
GUIDE_SLOPE = 2.0  # × the cheapest cost per metre: what the guide charges per metre of detour (tuned: p95 ÷ 2)


class Detour:
    """Extra length (m) of a disc's shortest way to the goal around obstacles over the straight line, on a
    grid of DETOUR_CELL_M cells around the start and goal (0 outside it, or where no way is found)."""

    def __init__(self, scene: Scene, goal, start, radius: float, pad: float = 0.5, cell: float = DETOUR_CELL_M):
        lo = np.minimum(goal, start[:2]) - pad
        hi = np.maximum(goal, start[:2]) + pad
        self.lo, self.cell, self.goal = lo, cell, np.asarray(goal, float)
        nx, ny = (np.ceil((hi - lo) / cell).astype(int) + 1)
        self.shape = (nx, ny)
        cx = lo[0] + cell * np.arange(nx)
        cy = lo[1] + cell * np.arange(ny)
        X, Y = np.meshgrid(cx, cy, indexing="ij")
        blocked = np.zeros((nx, ny), bool)
        rects = scene.inflated
        reach_all = np.hypot(rects[:, 3], rects[:, 4]) + radius
        inside = ((rects[:, 0] + reach_all >= lo[0]) & (rects[:, 0] - reach_all <= hi[0])
                  & (rects[:, 1] + reach_all >= lo[1]) & (rects[:, 1] - reach_all <= hi[1]))
        for x, y, yaw, hl, hw in rects[inside]:  # cells whose centre is within `radius` of the rectangle
            reach = math.hypot(hl, hw) + radius
            i0, i1 = np.searchsorted(cx, [x - reach, x + reach])
            j0, j1 = np.searchsorted(cy, [y - reach, y + reach])
            if i0 >= i1 or j0 >= j1:
                continue
            c, s = math.cos(yaw), math.sin(yaw)
            dx, dy = X[i0:i1, j0:j1] - x, Y[i0:i1, j0:j1] - y
            u, v = np.abs(c * dx + s * dy) - hl, np.abs(-s * dx + c * dy) - hw
            blocked[i0:i1, j0:j1] |= np.hypot(np.maximum(u, 0), np.maximum(v, 0)) <= radius
        self.straight = np.hypot(X - goal[0], Y - goal[1])
        sources = np.flatnonzero((self.straight <= max(scene.tolerance_m, cell)).ravel() & ~blocked.ravel())
        free = ~blocked.ravel()
        index = np.arange(nx * ny).reshape(nx, ny)
        rows, cols, weights = [], [], []
        for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):  # 8-connected: each undirected edge once
            a = index[0:nx - di, 0:ny - dj] if dj >= 0 else index[0:nx - di, -dj:ny]
            b = index[di:nx, dj:ny] if dj >= 0 else index[di:nx, 0:ny + dj]
            a, b = a.ravel(), b.ravel()
            ok = free[a] & free[b]
            rows.append(a[ok])
            cols.append(b[ok])
            weights.append(np.full(ok.sum(), cell * math.hypot(di, dj)))
        r, c_, w = np.concatenate(rows), np.concatenate(cols), np.concatenate(weights)
        graph = coo_matrix((np.r_[w, w], (np.r_[r, c_], np.r_[c_, r])), shape=(nx * ny, nx * ny)).tocsr()
        if sources.size:
            geo = dijkstra(graph, indices=sources, min_only=True).reshape(nx, ny)
        else:
            geo = np.full((nx, ny), np.inf)
        extra = geo - self.straight
        self.extra = np.where(np.isfinite(extra), np.maximum(extra, 0.0), 0.0)

    def at(self, x: float, y: float) -> float:
        i = int(round((x - self.lo[0]) / self.cell))
        j = int(round((y - self.lo[1]) / self.cell))
        if 0 <= i < self.shape[0] and 0 <= j < self.shape[1]:
            return float(self.extra[i, j])
        return 0.0


def stance_radius(steps: StepSet) -> float:
    """Half the width of the robot's stance: half the feet's lateral spacing plus a sole's half width (m)."""
    spacing = max(abs(o[1]) for o in steps.other.values())
    return 0.5 * spacing + max(hw for _, _, _, hw in steps.soles.values())


def mha_star(steps: StepSet, scene: Scene, w1: float = 1.5, w2: float = GUIDE_FACTOR, max_expansions: int = DEFAULT_EXPANSIONS,
             deadline_s: float | None = None, guide_slope: float = GUIDE_SLOPE) -> Plan:
    """A footstep sequence from the scene's start to its goal costing at most w₁·w₂ × the cheapest (module
    docstring). Raises `InfeasibleTask` with the reason when none is found."""
    for name, w in (("w1", w1), ("w2", w2)):
        if not (math.isfinite(w) and w >= 1.0):
            raise InvalidInput(f"{name} must be a number ≥ 1, got {w!r}")
    t0 = time.perf_counter()
    goal = goal_check(scene)
    pose, name = start_state(steps, scene)
    tol = scene.tolerance_m
    obstacles = Obstacles(scene, max(steps.local_reach.values()))
    h0 = admissible_heuristic(steps, goal, tol, steps.cost_to_go(tol))
    detour = Detour(scene, goal, pose, stance_radius(steps)) if len(scene.obstacles) else None
    per_m = guide_slope * steps.cost_per_m  # the guide's price of a metre of detour (it need not be a bound)

    def h1(p, n, base):
        return base + per_m * detour.at(p[0], p[1]) if detour is not None else base

    def reached(p):
        return math.hypot(p[0] - goal[0], p[1] - goal[1]) <= tol

    method = f"SMHA* (cost ≤ {w1 * w2:g} × optimal)"
    if reached(pose):
        return Plan([], [pose], 0.0, method, 0, time.perf_counter() - t0)
    k0 = state_key(pose, name)
    g = {k0: 0.0}
    state = {k0: (pose, name)}
    parents = {k0: None}
    expanded: dict[tuple, float] = {}  # g at which a state was last expanded (by either queue)
    closed_anchor, closed_guide = set(), set()
    hs = {k0: h0(pose, name)}
    tie = 0
    anchor = [(w1 * hs[k0], 0.0, tie, k0)]
    guide = [(w1 * h1(pose, name, hs[k0]), 0.0, tie, k0)]
    best_goal, goal_key, expansions = math.inf, None, 0

    def top(heap, closed):
        while heap:
            f, gg, _, k = heap[0]
            if gg != g[k] or k in closed or expanded.get(k) == gg:
                heapq.heappop(heap)
                continue
            return f
        return math.inf

    def expand(k):
        nonlocal tie, best_goal, goal_key, expansions
        expansions += 1
        expanded[k] = g[k]
        p, n = state[k]
        moves = steps.moves.get(n, [])
        for move, fine in zip(moves, valid_moves(steps, obstacles, p, n) if moves else ()):
            if not fine:
                continue
            landing = compose_one(p, move.placement)
            k2 = state_key(landing, move.end)
            g2 = g[k] + move.cost
            if g2 >= g.get(k2, math.inf):
                continue
            g[k2], state[k2], parents[k2] = g2, (landing, move.end), (k, move, p)
            if reached(landing):
                if g2 < best_goal:
                    best_goal, goal_key = g2, k2
                continue
            if k2 not in hs:
                hs[k2] = h0(landing, move.end)
            tie += 1
            if k2 not in closed_anchor:
                heapq.heappush(anchor, (g2 + w1 * hs[k2], g2, tie, k2))
            if k2 not in closed_guide:
                heapq.heappush(guide, (g2 + w1 * h1(landing, move.end, hs[k2]), g2, tie, k2))

    while True:
        f0 = top(anchor, closed_anchor)
        if f0 == math.inf:
            break
        f1 = top(guide, closed_guide)
        if f1 <= w2 * f0:
            if best_goal <= f1:
                break
            k = heapq.heappop(guide)[3]
            expand(k)
            closed_guide.add(k)
        else:
            if best_goal <= f0:
                break
            k = heapq.heappop(anchor)[3]
            expand(k)
            closed_anchor.add(k)
        if expansions > max_expansions:
            raise InfeasibleTask(f"no footstep sequence found within {max_expansions} expansions")
        if deadline_s is not None and time.perf_counter() - t0 > deadline_s:
            raise InfeasibleTask(f"deadline of {deadline_s} s exceeded after {expansions} expansions")
    if goal_key is None:
        raise InfeasibleTask(f"no footstep sequence reaches the goal: the reachable states ({expansions}) are exhausted")
    return unwind(parents, goal_key, state[goal_key][0], best_goal, method, expansions, time.perf_counter() - t0)
