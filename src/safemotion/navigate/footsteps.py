"""Footstep planning among obstacles with the certified step library (docs/SPEC.md §6.3).

A state is (pose of the loaded sole frame in the world (x, y, yaw), the posture the robot stands in):
after a step A → B and its transfer the robot stands in B loaded on B's placed foot, and the steps that may
follow are the library's B → C. Step B → C lands C's placed foot at pose ∘ placement(C). A step is valid
when neither its landing footprint nor the swing sole's **swept footprint** (a rigorous interval
enclosure of the swing sole over the whole swing, `StepSet.swept`) touches an inflated obstacle.

Two searches over the same states and step costs (the library's duration or energy, swing + transfer):
- `tree_search`: the thesis's exhaustive breadth-first tree (no pruning) to a depth limit — the baseline,
  exponential in the depth;
- `astar`: A* with an admissible, consistent heuristic: c_min × the fewest steps that can bring a sole
  origin within tolerance — each foot moves at most D₂ (the longest two-step move of one foot in the
  library) every second step, so from the loaded sole at distance d₀ and the other at d₁ that is
  min(2⌈(d₀ − tol)/D₂⌉, 2⌈(d₁ − tol)/D₂⌉ − 1); c_min the cheapest step — and, tighter almost everywhere,
  the free-space cost-to-go table of `navigate.cost_to_go` (a proven lower bound, consistent); the max of
  the two. States already expanded (same pose to 1 µm / 1 µrad and posture) are closed. Successors are
  checked per node in one batch (`valid_moves`), through a spatial filter when obstacles are many.
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass, field

import numpy as np

from safemotion.errors import InfeasibleTask, InvalidInput
from safemotion.io import FORMATS
from safemotion.library.store import Library
from safemotion.navigate.collision import collides, corners, separated_not
from safemotion.navigate.cost_to_go import CELL_M, EXTENT_M, CostToGo
from safemotion.navigate.cost_to_go import cached as cached_cost_to_go
from safemotion.navigate.scene import Scene
from safemotion.navigate.swept import swept_footprint
from safemotion.robot.load import Robot
from safemotion.robot.workspace import Workspace
from safemotion.tasks.postures import placement, posture
from safemotion.tasks.postures import step as graph_step

SWEPT_INTERVALS = 16  # time intervals of the swing whose sole enclosures make up the swept footprint
MAX_TREE_DEPTH = 12  # tree_search: measured 0.4 s at depth 10, 2.2 s at 12, 16 s at 14 (×≈3 a level)
MAX_EXPANSIONS = 10_000_000  # A*/MHA* expansion limit accepted
DEFAULT_EXPANSIONS = 200_000  # A*/MHA* expansion limit by default
DEFAULT_TREE_DEPTH = 6


def compose(pose, local) -> np.ndarray:
    """World pose (x, y, yaw) of a frame at `local` (x, y, yaw) in the frame at `pose`; broadcasts."""
    pose, local = np.asarray(pose, float), np.asarray(local, float)
    c, s = np.cos(pose[..., 2]), np.sin(pose[..., 2])
    return np.stack(
        [
            pose[..., 0] + c * local[..., 0] - s * local[..., 1],
            pose[..., 1] + s * local[..., 0] + c * local[..., 1],
            _wrap(pose[..., 2] + local[..., 2]),
        ],
        axis=-1,
    )


def compose_one(pose, local) -> tuple[float, float, float]:
    """`compose` of one pose, in plain floats (the search's inner loop)."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return (
        pose[0] + c * local[0] - s * local[1],
        pose[1] + s * local[0] + c * local[1],
        math.remainder(pose[2] + local[2], 2 * math.pi),
    )


def invert(local) -> np.ndarray:
    x, y, yaw = (float(v) for v in local)
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([-c * x - s * y, s * x - c * y, -yaw])


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


@dataclass(frozen=True)
class Move:
    """One library step as a footstep move (poses in its support sole frame)."""

    name: str
    start: str  # posture A
    end: str  # posture B
    support: str  # foot that carries the robot during the swing
    landed: str  # foot that lands (and carries the robot after the transfer)
    placement: tuple[float, float, float]  # landed sole (x, y, yaw) in the support sole frame
    cost: float
    duration_s: float
    swept: np.ndarray = field(repr=False)  # (K, 5) rectangles, support sole frame, enclosing the swing sole


class StepSet:
    """The certified steps of a library as moves, with the robot's sole rectangles; `workspace` keeps the
    placements and swept-footprint certifiers (default: the step set's own)."""

    def __init__(
        self, robot: Robot, library: Library, cost: str = "library", workspace: Workspace | None = None
    ):
        self.robot, self.library = robot, library
        self.workspace = ws = Workspace.of(robot, workspace)
        self.soles = {f: _sole_rectangle(robot, f) for f in ("right", "left")}
        self.moves: dict[str, list[Move]] = {}
        for name, entry in sorted(library.steps.items()):
            if not entry.get("certified"):
                continue
            s = graph_step(name)
            swing = library.motion(name, "swing")
            move = Move(
                name,
                s.start.name,
                s.end.name,
                s.support,
                s.swing,
                placement(robot, s.end, ws),
                float(entry["cost"]) if cost == "library" else float(entry["duration_s"]),
                float(entry["duration_s"]),
                swept_footprint(robot, swing, workspace=ws),
            )
            self.moves.setdefault(s.start.name, []).append(move)
        if not self.moves:
            raise InvalidInput(
                f"library {str(library.folder)!r} has no certified step to plan footsteps with"
            )
        every = [m for ms in self.moves.values() for m in ms]
        self.cheapest, self.costliest = min(m.cost for m in every), max(m.cost for m in every)
        # the other foot (the one the next step moves), in the loaded sole's frame, for each posture
        self.other = {n: invert(placement(robot, posture(n), ws)) for n in self.moves}
        self.reach2_m = max(
            math.hypot(*(np.asarray(m.placement[:2]) - self.other[n][:2]))
            for n, ms in self.moves.items()
            for m in ms
        )
        self.bounds = {m.name: self._bounding_circle(m) for m in every}
        # per posture, every move's landing footprint and swept footprint in the support sole frame, stacked
        self.local_shapes = {
            n: np.stack([np.vstack([self.footprint(m.landed, m.placement)[None], m.swept]) for m in ms])
            for n, ms in self.moves.items()
        }
        self.local_circles = {n: np.array([self.bounds[m.name] for m in ms]) for n, ms in self.moves.items()}
        self.local_reach = {
            n: float(np.max(np.hypot(c[:, 0], c[:, 1]) + c[:, 2])) for n, c in self.local_circles.items()
        }
        self.local_circles_list = {
            n: [tuple(map(float, row)) for row in c] for n, c in self.local_circles.items()
        }
        self.local_trig = {n: (np.cos(v[..., 2]), np.sin(v[..., 2])) for n, v in self.local_shapes.items()}
        # cost per metre: a foot's two-step move of length δ costs at least the two steps' cost
        incoming = {
            n: min(m.cost for ms in self.moves.values() for m in ms if m.end == n) for n in self.moves
        }
        moved = [
            (incoming[n] + m.cost, math.hypot(*(np.asarray(m.placement[:2]) - self.other[n][:2])))
            for n, ms in self.moves.items()
            for m in ms
        ]
        self.cost_per_m = min(c / d for c, d in moved if d > 1e-9)
        self._cost_to_go: dict[tuple, CostToGo] = {}

    def cost_to_go(self, tol: float, cell_m: float = CELL_M, extent_m: float = EXTENT_M) -> CostToGo:
        """The free-space cost-to-go table for goal tolerance `tol` (`navigate.cost_to_go`; built once per
        tolerance and library, ~6 s, then read from the cache folder)."""
        key = (round(tol, 9), cell_m, extent_m)
        if key not in self._cost_to_go:
            w = max(math.hypot(*o[:2]) for o in self.other.values())  # the other sole's farthest offset
            far = lambda d, n: np.maximum(0.0, self.cost_per_m * (d - w - tol) - self.costliest)  # noqa: E731
            self._cost_to_go[key] = cached_cost_to_go(
                self.moves, tol, far, [self.cost_per_m, w, self.costliest], cell_m, extent_m
            )
        return self._cost_to_go[key]

    def _bounding_circle(self, move: Move) -> tuple[float, float, float]:
        """(x, y, r), support sole frame: a circle holding the landing footprint and the swept footprint."""
        shapes = np.vstack([self.footprint(move.landed, move.placement)[None], move.swept])
        pts = corners(shapes).reshape(-1, 2)
        centre = (pts.min(axis=0) + pts.max(axis=0)) / 2
        return float(centre[0]), float(centre[1]), float(np.linalg.norm(pts - centre, axis=1).max()) + 1e-9

    def footprint(self, foot: str, pose) -> np.ndarray:
        """(…, 5) rectangle of `foot`'s sole at sole-frame pose(s) (x, y, yaw) in the world."""
        cx, cy, hl, hw = self.soles[foot]
        pose = np.asarray(pose, float)
        centre = compose(pose, np.array([cx, cy, 0.0]))
        return np.concatenate([centre, np.broadcast_to([hl, hw], pose.shape[:-1] + (2,))], axis=-1)

    def swept_world(self, move: Move, support_pose) -> np.ndarray:
        """(K, 5) world rectangles of `move`'s swept footprint from the support sole at `support_pose`."""
        r = move.swept
        centre = compose(np.broadcast_to(support_pose, (len(r), 3)), np.c_[r[:, :2], r[:, 2]])
        return np.c_[centre, r[:, 3:]]


def _sole_rectangle(robot: Robot, foot: str) -> tuple[float, float, float, float]:
    (x0, x1), (y0, y1) = robot.soles[foot]["x"], robot.soles[foot]["y"]
    return (x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 2, (y1 - y0) / 2


def start_state(steps: StepSet, scene: Scene) -> tuple[np.ndarray, str]:
    """(loaded sole pose, posture) at the start; refuses a start posture on the wrong foot or in collision."""
    name = scene.start_posture or ("L4" if scene.support == "right" else "R4")
    p = posture(name)
    if p.placed != scene.support:
        raise InvalidInput(
            f"start posture {name!r} has the weight on its {p.placed} foot, the scene's start is the "
            f"{scene.support} sole: use a posture whose placed foot is the {scene.support} one"
        )
    pose = np.asarray(scene.start, float)
    other = compose(pose, invert(placement(steps.robot, p, steps.workspace)))
    feet = np.stack([steps.footprint(scene.support, pose), steps.footprint(p.support, other)])
    if len(scene.obstacles) and np.any(collides(feet, scene.inflated)):
        raise InfeasibleTask("the start is in collision: a foot touches an obstacle (inflated by the margin)")
    return pose, name


class Obstacles:
    """The scene's inflated obstacles with their bounding circles (a cheap first filter) and, for many
    obstacles, a spatial filter: square buckets of side `reach` (m), each listing the obstacles whose
    circle comes within `reach` of it, so a query at (x, y) looks at its own bucket only."""

    BUCKETS_FROM = 32  # obstacles: below this a plain scan is as fast

    def __init__(self, scene: Scene, reach: float = 0.5):
        self.rects = scene.inflated
        self.centres = self.rects[:, :2]
        self.radii = np.hypot(self.rects[:, 3], self.rects[:, 4])
        self.count = len(self.rects)
        self.cx, self.cy, self.rr = (
            self.centres[:, 0].tolist(),
            self.centres[:, 1].tolist(),
            self.radii.tolist(),
        )
        self.reach, self.buckets = reach, None
        if len(self.rects) >= self.BUCKETS_FROM:
            lo = np.floor((self.centres - (self.radii + reach)[:, None]) / reach).astype(int)
            hi = np.floor((self.centres + (self.radii + reach)[:, None]) / reach).astype(int)
            span = int((hi - lo).max()) + 1  # every (obstacle, cell) pair at once, then grouped by cell
            di, dj = np.meshgrid(np.arange(span), np.arange(span), indexing="ij")
            i = lo[:, 0, None] + di.ravel()[None, :]
            j = lo[:, 1, None] + dj.ravel()[None, :]
            keep = (i <= hi[:, 0, None]) & (j <= hi[:, 1, None])
            k = np.broadcast_to(np.arange(len(lo))[:, None], i.shape)[keep]
            i, j = i[keep], j[keep]
            cell = self._cell_key(i, j)
            order = np.argsort(cell, kind="stable")
            self.buckets = (cell[order], k[order])  # sorted cell keys, the obstacle of each
        self._empty = np.zeros(0, int)
        self._all = np.arange(len(self.rects))

    @staticmethod
    def _cell_key(i, j):
        return (np.asarray(i, np.int64) << 32) + (np.asarray(j, np.int64) + (1 << 31))

    def candidates(self, x: float, y: float) -> np.ndarray:
        """Indices of the obstacles that may come within `reach` of (x, y) (all of them, or its bucket's)."""
        if self.buckets is None:
            return self._all
        keys, which = self.buckets
        key = (math.floor(x / self.reach) << 32) + (math.floor(y / self.reach) + (1 << 31))
        a, b = np.searchsorted(keys, [key, key + 1])
        return which[a:b]


def valid_moves(steps: StepSet, obstacles: Obstacles, support_pose, posture_name: str) -> list[bool]:
    """For the moves from `posture_name` at `support_pose`: neither landing nor swept footprint touches an
    obstacle. One batch per node: bounding circles (plain floats: a node sees a few obstacles) clear most
    (move, obstacle) pairs, separating axes decide the rest in one NumPy call, the obstacles brought into
    the support sole frame once."""
    n_moves = len(steps.moves[posture_name])
    if not obstacles.count:
        return [True] * n_moves
    x, y, yaw = support_pose
    reach = steps.local_reach[posture_name]
    cx, cy, rr = obstacles.cx, obstacles.cy, obstacles.rr
    candidates = obstacles.candidates(x, y).tolist() if obstacles.reach >= reach else range(obstacles.count)
    near = [k for k in candidates if math.hypot(cx[k] - x, cy[k] - y) <= reach + rr[k]]
    if not near:
        return [True] * n_moves
    c, s = math.cos(yaw), math.sin(yaw)
    local = [(c * (cx[k] - x) + s * (cy[k] - y), -s * (cx[k] - x) + c * (cy[k] - y)) for k in near]
    pairs_m, pairs_o = [], []
    for i, (mx, my, mr) in enumerate(steps.local_circles_list[posture_name]):
        for j, k in enumerate(near):
            if math.hypot(mx - local[j][0], my - local[j][1]) <= mr + rr[k]:
                pairs_m.append(i)
                pairs_o.append(j)
    ok = [True] * n_moves
    if pairs_m:
        rects = obstacles.rects[near]
        rects[:, 0], rects[:, 1] = [u for u, _ in local], [v for _, v in local]
        rects[:, 2] -= yaw
        m, o = np.array(pairs_m), np.array(pairs_o)
        ca, sa = steps.local_trig[posture_name]
        b = rects[o][:, None, :]
        hit = separated_not(
            steps.local_shapes[posture_name][m], b, ca[m], sa[m], np.cos(b[..., 2]), np.sin(b[..., 2])
        ).any(axis=1)
        for i in m[hit].tolist():
            ok[i] = False
    return ok


_ROUND = 6755399441055744.0  # 1.5 · 2⁵²: (v + _ROUND) − _ROUND rounds v to an integer (|v| < 2⁵¹), in floats


def state_key(pose, name: str) -> tuple:
    """The state's identity: pose to 1 µm / 1 µrad, and posture."""
    return (
        (pose[0] * 1e6 + _ROUND) - _ROUND,
        (pose[1] * 1e6 + _ROUND) - _ROUND,
        (math.remainder(pose[2], 2 * math.pi) * 1e6 + _ROUND) - _ROUND,
        name,
    )


@dataclass
class Plan:
    moves: list[Move]
    poses: list[np.ndarray]  # loaded sole pose before each move, then after the last
    cost: float
    method: str
    expansions: int
    seconds: float


def goal_check(scene: Scene):
    if scene.goal is None:
        raise InvalidInput("footstep search needs a scene with a 'goal' (a moving 'target' is for `follow`)")
    goal = np.asarray(scene.goal, float)
    if len(scene.inflated) and np.any(
        collides(np.array([[goal[0], goal[1], 0.0, 0.0, 0.0]]), scene.inflated)
    ):
        raise InfeasibleTask(
            f"the goal ({goal[0]:.3f}, {goal[1]:.3f}) m lies inside an obstacle (inflated by the margin)"
        )
    return goal


def admissible_heuristic(steps: StepSet, goal, tol: float, table: CostToGo | None):
    """h(pose, posture): a consistent lower bound of the cost to bring the loaded sole origin within `tol`
    of `goal` (module docstring): the analytic bound, and the table's when given."""
    gx, gy, cheapest, per_m, costliest = (
        float(goal[0]),
        float(goal[1]),
        steps.cheapest,
        steps.cost_per_m,
        steps.costliest,
    )
    others = {k: (float(v[0]), float(v[1])) for k, v in steps.other.items()}
    d2 = steps.reach2_m

    def h(p, n):
        dx, dy = gx - p[0], gy - p[1]
        d0 = math.hypot(dx, dy)
        if d0 <= tol:
            return 0.0
        c, s = math.cos(p[2]), math.sin(p[2])
        ux, uy = c * dx + s * dy, -s * dx + c * dy  # the goal in the loaded sole frame
        ox, oy = others[n]
        d1 = math.hypot(ux - ox, uy - oy)  # from the other sole's origin
        pairs_0 = math.ceil((d0 - tol) / d2 - 1e-12)
        pairs_1 = max(1, math.ceil((d1 - tol) / d2 - 1e-12))
        # each pair of steps moves the goal-reaching foot δ for ≥ cost_per_m · δ; the first pair may be a
        # single step (the other foot's): one step's cost less
        bound = max(min(2 * pairs_0, 2 * pairs_1 - 1) * cheapest, per_m * (min(d0, d1) - tol) - costliest)
        if table is not None:
            bound = max(bound, table.lookup(ux, uy, n))
        return bound

    return h


def astar(
    steps: StepSet,
    scene: Scene,
    weight: float = 1.0,
    max_expansions: int = DEFAULT_EXPANSIONS,
    deadline_s: float | None = None,
    partial: bool = False,
    heuristic: str = "table",
) -> Plan:
    """Cheapest footstep sequence from the scene's start to its goal (A*, module docstring; `heuristic`
    "table" adds the free-space cost-to-go table of `navigate.cost_to_go` to the analytic bound); with
    `weight` w > 1 (weighted A*: f = g + w·h) a sequence costing at most w × the cheapest, found sooner.
    With `partial`, running out of expansions, time or states returns the path to the expanded state
    nearest the goal by the heuristic (method "... (partial)") instead of raising."""
    search = AStar(steps, scene, weight, heuristic)
    plan = search.run(deadline_s, max_expansions)
    if plan is not None:
        return plan
    if partial and search.partial() is not None:
        return search.partial()
    raise InfeasibleTask(search.reason)


class AStar:
    """(Weighted) A* over footstep states that can be run in slices (`run`): the follower spreads one
    search over several decisions, stepping in place meanwhile."""

    def __init__(
        self,
        steps: StepSet,
        scene: Scene,
        weight: float = 1.0,
        heuristic: str = "table",
        obstacles: "Obstacles | None" = None,
    ):
        if not (math.isfinite(weight) and weight >= 1.0):
            raise InvalidInput(f"weight must be a number ≥ 1 (1: optimal), got {weight!r}")
        if heuristic not in ("table", "analytic"):
            raise InvalidInput(
                f"heuristic must be 'table' (free-space cost-to-go) or 'analytic', got {heuristic!r}"
            )
        t0 = time.perf_counter()
        self.steps, self.scene, self.weight = steps, scene, weight
        self.goal = goal_check(scene)
        self.start = start_state(steps, scene)
        self.obstacles = obstacles or Obstacles(
            scene, max(steps.local_reach.values())
        )  # the scene's, inflated
        self.tol = scene.tolerance_m
        self.h = admissible_heuristic(
            steps, self.goal, self.tol, steps.cost_to_go(self.tol) if heuristic == "table" else None
        )
        pose, name = self.start
        h0 = self.h(pose, name)
        self.tie = 0
        self.frontier = [(weight * h0, 0.0, 0, pose, name, None, h0)]
        self.parents: dict[tuple, tuple] = {}
        self.best_g = {state_key(pose, name): 0.0}
        self.expansions = 0
        self.method = "astar" if weight == 1.0 else f"weighted astar (w = {weight:g})"
        self.nearest = (math.inf, 0.0, None, None)  # (h, g, key, pose) of the expanded state nearest the goal
        self.reason = ""
        self.seconds = time.perf_counter() - t0
        self.plan: Plan | None = (
            Plan([], [pose], 0.0, self.method, 0, self.seconds) if self._reached(pose) else None
        )

    def _reached(self, p) -> bool:
        return math.hypot(p[0] - self.goal[0], p[1] - self.goal[1]) <= self.tol

    def partial(self) -> Plan | None:
        """The path to the expanded state nearest the goal (by the heuristic), if any."""
        _, g, key, pose = self.nearest
        if key is None:
            return None
        return unwind(self.parents, key, pose, g, self.method + " (partial)", self.expansions, self.seconds)

    def run(
        self, seconds: float | None = None, max_expansions: int = 200_000, min_expansions: int = 0
    ) -> Plan | None:
        """Search on for at most `seconds` (None: no limit; not before `min_expansions` in this slice) and
        until `max_expansions` in all: the plan, or None (not found yet, or never: `reason` says which and
        `exhausted` is set)."""
        if self.plan is not None:
            return self.plan
        t0 = time.perf_counter()
        frontier, parents = self.frontier, self.parents
        floor = self.expansions + min_expansions
        try:
            while frontier:
                if seconds is not None and self.expansions >= floor and time.perf_counter() - t0 > seconds:
                    self.reason = f"deadline of {seconds} s exceeded after {self.expansions} expansions"
                    return None
                item = heapq.heappop(frontier)
                f, g, _, p, n, via, hp = item
                key = state_key(p, n)
                if key in parents:
                    continue
                if self._reached(p):
                    parents[key] = via
                    self.plan = unwind(
                        parents,
                        key,
                        p,
                        g,
                        self.method,
                        self.expansions,
                        self.seconds + time.perf_counter() - t0,
                    )
                    return self.plan
                if self.expansions >= max_expansions:
                    heapq.heappush(frontier, item)  # still to expand if the search is resumed with more
                    self.reason = f"no footstep sequence found within {max_expansions} expansions"
                    return None
                parents[key] = via
                if via is not None and (hp, g) < self.nearest[:2]:
                    self.nearest = (hp, g, key, p)
                self.expansions += 1
                self._expand(key, g, p, n)
            self.reason = (
                f"no footstep sequence reaches the goal: the reachable states ({self.expansions}) "
                "are exhausted"
            )
            return None
        finally:
            self.seconds += time.perf_counter() - t0

    def _expand(self, key: tuple, g: float, p, n: str) -> None:
        """Push onto the frontier every valid move from state `key` (support sole pose `p` = (x m, y m,
        yaw rad) in the world frame, posture `n`, reached at cost `g`) to a state not expanded yet and
        reached more cheaply than before."""
        steps, weight, h, frontier, parents, best_g = (
            self.steps,
            self.weight,
            self.h,
            self.frontier,
            self.parents,
            self.best_g,
        )
        moves = steps.moves.get(n, [])
        ok = valid_moves(steps, self.obstacles, p, n) if moves else ()
        for move, fine in zip(moves, ok):
            if not fine:
                continue
            landing = compose_one(p, move.placement)
            k2 = state_key(landing, move.end)
            g2 = g + move.cost
            if k2 in parents or g2 >= best_g.get(k2, math.inf):
                continue
            best_g[k2] = g2
            self.tie += 1
            h2 = h(landing, move.end)
            heapq.heappush(frontier, (g2 + weight * h2, g2, self.tie, landing, move.end, (key, move, p), h2))

    @property
    def exhausted(self) -> bool:
        return self.plan is None and not self.frontier


def unwind(parents, key, final_pose, cost, method, expansions, seconds) -> Plan:
    moves, poses = [], [final_pose]
    while parents[key] is not None:
        prev, move, pose = parents[key]
        moves.append(move)
        poses.append(pose)
        key = prev
    moves.reverse()
    poses.reverse()
    return Plan(moves, poses, cost, method, expansions, seconds)


def tree_search(steps: StepSet, scene: Scene, depth: int = DEFAULT_TREE_DEPTH) -> Plan:
    """The thesis's tree search: every sequence of ≤ `depth` valid steps, breadth first, no pruning; the
    cheapest one that reaches the goal (ties: the shortest). Exponential in `depth` (≤ MAX_TREE_DEPTH)."""
    if isinstance(depth, bool) or not isinstance(depth, int) or not 1 <= depth <= MAX_TREE_DEPTH:
        raise InvalidInput(
            f"tree search depth must be an integer in [1, {MAX_TREE_DEPTH}] (exponential: "
            f"depth {MAX_TREE_DEPTH} takes seconds), got {depth!r}"
        )
    t0 = time.perf_counter()
    goal = goal_check(scene)
    pose, name = start_state(steps, scene)
    reached = lambda p: math.hypot(p[0] - goal[0], p[1] - goal[1]) <= scene.tolerance_m  # noqa: E731
    if reached(pose):
        return Plan([], [pose], 0.0, "tree", 0, time.perf_counter() - t0)
    obstacles = Obstacles(scene, max(steps.local_reach.values()))
    level = [(pose, name, 0.0, [], [])]
    best, expansions = None, 0
    for _ in range(depth):
        nxt = []
        for p, n, g, moves, poses in level:
            expansions += 1
            options = steps.moves.get(n, [])
            for move, fine in zip(options, valid_moves(steps, obstacles, p, n) if options else ()):
                if not fine:
                    continue
                landing = compose_one(p, move.placement)
                item = (landing, move.end, g + move.cost, moves + [move], poses + [p])
                if reached(landing):
                    if best is None or item[2] < best[2] - 1e-12:
                        best = item
                else:
                    nxt.append(item)
        level = nxt
    if best is None:
        raise InfeasibleTask(f"no sequence of ≤ {depth} steps reaches the goal ({expansions} nodes expanded)")
    return Plan(best[3], best[4] + [best[0]], best[2], "tree", expansions, time.perf_counter() - t0)


def footsteps_dict(steps: StepSet, scene: Scene, plan: Plan) -> dict:
    """The `safemotion.footsteps/1` form of a plan: world poses of the sole frames, times, the soles."""
    out, t = [], 0.0
    for move, pose, landing in zip(plan.moves, plan.poses, plan.poses[1:]):
        out.append(
            {
                "step": move.name,
                "support": move.support,
                "support_pose": [float(v) for v in pose],
                "landing_pose": [float(v) for v in landing],
                "t_start": t,
                "t_end": t + move.duration_s,
            }
        )
        t += move.duration_s
    soles = {
        f: {"x": list(steps.robot.soles[f]["x"]), "y": list(steps.robot.soles[f]["y"])} for f in steps.soles
    }
    return {
        "format": FORMATS["footsteps"],
        "robot": steps.robot.name,
        "library": str(steps.library.folder),
        "start": {
            "support": scene.support,
            "pose": [float(v) for v in scene.start],
            "posture": scene.start_posture or ("L4" if scene.support == "right" else "R4"),
        },
        "goal": list(scene.goal) if scene.goal is not None else None,
        "tolerance_m": scene.tolerance_m,
        "steps": out,
        "cost": plan.cost,
        "duration_s": t,
        "method": plan.method,
        "expansions": plan.expansions,
        "seconds": plan.seconds,
        "soles": {**soles, "frame": "sole frame: x forward, y left (m)"},
    }
