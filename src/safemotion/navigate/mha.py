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
from safemotion.navigate.footsteps import (
    DEFAULT_EXPANSIONS,
    Obstacles,
    Plan,
    StepSet,
    admissible_heuristic,
    compose_one,
    goal_check,
    start_state,
    state_key,
    unwind,
    valid_moves,
)
from safemotion.navigate.scene import Scene

DETOUR_CELL_M = 0.05
GUIDE_FACTOR = 4 / 3  # w₂ of the command line's `--method mha` (w₁ = the bound / w₂)
GUIDE_SLOPE = (
    2.0  # × the cheapest cost per metre: what the guide charges per metre of detour (tuned: p95 ÷ 2)
)


class Detour:
    """Extra length (m) of a disc's shortest way to the goal around obstacles over the straight line, on a
    grid of DETOUR_CELL_M cells around the start and goal (0 outside it, or where no way is found)."""

    def __init__(
        self, scene: Scene, goal, start, radius: float, pad: float = 0.5, cell: float = DETOUR_CELL_M
    ):
        lo = np.minimum(goal, start[:2]) - pad
        hi = np.maximum(goal, start[:2]) + pad
        self.lo, self.cell, self.goal = lo, cell, np.asarray(goal, float)
        nx, ny = np.ceil((hi - lo) / cell).astype(int) + 1
        self.shape = (nx, ny)
        cx = lo[0] + cell * np.arange(nx)
        cy = lo[1] + cell * np.arange(ny)
        X, Y = np.meshgrid(cx, cy, indexing="ij")
        blocked = np.zeros((nx, ny), bool)
        rects = scene.inflated
        reach_all = np.hypot(rects[:, 3], rects[:, 4]) + radius
        inside = (
            (rects[:, 0] + reach_all >= lo[0])
            & (rects[:, 0] - reach_all <= hi[0])
            & (rects[:, 1] + reach_all >= lo[1])
            & (rects[:, 1] - reach_all <= hi[1])
        )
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
            a = index[0 : nx - di, 0 : ny - dj] if dj >= 0 else index[0 : nx - di, -dj:ny]
            b = index[di:nx, dj:ny] if dj >= 0 else index[di:nx, 0 : ny + dj]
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


class SharedSearch:
    """One SMHA* search (module docstring): g (the cost so far) of every state, its parent and its h₀, shared
    by the anchor and the guide queue — each a heap of (key, g, tie, state key) and its closed set — and the
    expansions. Poses are (x m, y m, yaw rad) of the loaded sole in the scene's frame."""

    def __init__(
        self,
        steps: StepSet,
        obstacles: Obstacles,
        goal: np.ndarray,
        tol: float,
        h0,
        detour: Detour | None,
        per_m: float,
        w1: float,
    ):
        self.steps, self.obstacles, self.goal, self.tol = steps, obstacles, goal, tol
        self.h0, self.detour, self.per_m, self.w1 = h0, detour, per_m, w1

    def guide_heuristic(self, p, h0: float) -> float:
        """h₁ = h₀ + the guide's price (per_m a metre) of the detour from `p` (no obstacle: h₀)."""
        return h0 + self.per_m * self.detour.at(p[0], p[1]) if self.detour is not None else h0

    def reached(self, p) -> bool:
        return math.hypot(p[0] - self.goal[0], p[1] - self.goal[1]) <= self.tol

    def start(self, pose: np.ndarray, name: str) -> None:
        """Both queues hold the start state `pose` in posture `name`, nothing expanded."""
        k0 = state_key(pose, name)
        self.g = {k0: 0.0}
        self.state = {k0: (pose, name)}
        self.parents = {k0: None}
        self.expanded: dict[tuple, float] = {}  # g at which a state was last expanded (by either queue)
        self.hs = {k0: self.h0(pose, name)}
        self.tie = 0
        self.anchor = ([(self.w1 * self.hs[k0], 0.0, self.tie, k0)], set())
        self.guide = ([(self.w1 * self.guide_heuristic(pose, self.hs[k0]), 0.0, self.tie, k0)], set())
        self.best_goal, self.goal_key, self.expansions = math.inf, None, 0

    def top(self, queue: tuple[list, set]) -> float:
        """The smallest key of `queue` once the stale entries are dropped (∞ when it is empty)."""
        heap, closed = queue
        while heap:
            f, gg, _, k = heap[0]
            if gg != self.g[k] or k in closed or self.expanded.get(k) == gg:
                heapq.heappop(heap)
                continue
            return f
        return math.inf

    def expand_top(self, queue: tuple[list, set]) -> None:
        """Expand `queue`'s best state and close it in that queue."""
        heap, closed = queue
        k = heapq.heappop(heap)[3]
        self.expand(k)
        closed.add(k)

    def expand(self, k: tuple) -> None:
        """Every valid move from state `k`: a cheaper way to a state updates it and enters both queues (the
        ones that have not closed it) unless it reaches the goal, which is only kept if the best so far."""
        self.expansions += 1
        self.expanded[k] = self.g[k]
        p, n = self.state[k]
        moves = self.steps.moves.get(n, [])
        for move, fine in zip(moves, valid_moves(self.steps, self.obstacles, p, n) if moves else ()):
            if not fine:
                continue
            landing = compose_one(p, move.placement)
            k2 = state_key(landing, move.end)
            g2 = self.g[k] + move.cost
            if g2 >= self.g.get(k2, math.inf):
                continue
            self.g[k2], self.state[k2], self.parents[k2] = g2, (landing, move.end), (k, move, p)
            if self.reached(landing):
                if g2 < self.best_goal:
                    self.best_goal, self.goal_key = g2, k2
                continue
            if k2 not in self.hs:
                self.hs[k2] = self.h0(landing, move.end)
            self.tie += 1
            if k2 not in self.anchor[1]:
                heapq.heappush(self.anchor[0], (g2 + self.w1 * self.hs[k2], g2, self.tie, k2))
            if k2 not in self.guide[1]:
                heapq.heappush(
                    self.guide[0],
                    (g2 + self.w1 * self.guide_heuristic(landing, self.hs[k2]), g2, self.tie, k2),
                )

    def run(self, w2: float, max_expansions: int, deadline_s: float | None, t0: float) -> None:
        """Expand the guide while its best key is within w₂ × the anchor's, else the anchor, until the best
        goal found is no costlier than the queue's best key or the anchor is empty; raises `InfeasibleTask`
        past `max_expansions` or `deadline_s` s after `t0` (perf_counter)."""
        while True:
            f0 = self.top(self.anchor)
            if f0 == math.inf:
                break
            f1 = self.top(self.guide)
            queue, f = (self.guide, f1) if f1 <= w2 * f0 else (self.anchor, f0)
            if self.best_goal <= f:
                break
            self.expand_top(queue)
            if self.expansions > max_expansions:
                raise InfeasibleTask(f"no footstep sequence found within {max_expansions} expansions")
            if deadline_s is not None and time.perf_counter() - t0 > deadline_s:
                raise InfeasibleTask(
                    f"deadline of {deadline_s} s exceeded after {self.expansions} expansions"
                )


def mha_star(
    steps: StepSet,
    scene: Scene,
    w1: float = 1.5,
    w2: float = GUIDE_FACTOR,
    max_expansions: int = DEFAULT_EXPANSIONS,
    deadline_s: float | None = None,
    guide_slope: float = GUIDE_SLOPE,
) -> Plan:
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
    search = SharedSearch(steps, obstacles, goal, tol, h0, detour, per_m, w1)
    method = f"SMHA* (cost ≤ {w1 * w2:g} × optimal)"
    if search.reached(pose):
        return Plan([], [pose], 0.0, method, 0, time.perf_counter() - t0)
    search.start(pose, name)
    search.run(w2, max_expansions, deadline_s, t0)
    if search.goal_key is None:
        raise InfeasibleTask(
            f"no footstep sequence reaches the goal: the reachable states ({search.expansions}) are exhausted"
        )
    return unwind(
        search.parents,
        search.goal_key,
        search.state[search.goal_key][0],
        search.best_goal,
        method,
        search.expansions,
        time.perf_counter() - t0,
    )
