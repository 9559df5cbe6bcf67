"""Directional following of a (possibly moving) target, step by step (docs/SPEC.md §6.4, thesis §6.4).

After every step the robot frame is the midpoint of the two sole origins, heading the mean of their yaws.
The target (re-read at the walking time reached) is at bearing θ in that frame. Obstacles, inflated by the
scene's margin: of the nearest one that hides the target (θ between its outermost corner bearings), take
the three corners nearest the robot, bearings α₁ ≥ α₂ ≥ α₃, and steer to ψ = θ if θ ≥ α₁ or θ ≤ α₃;
ψ = α₁ (pass on its left) if α₁ ≥ θ ≥ α₂; ψ = α₃ (pass on its right) if α₂ ≥ θ ≥ α₃. The step chosen is
the library step (from the current posture) whose heading change is nearest ψ, ties broken by the
progress towards the target.

The thesis's rule never checks the step it picks; in a cluttered scene it walks into obstacles (its
Fig. 6.13). Here every chosen step is checked (landing and certified swept footprints): with
`fallback=False` a colliding choice ends the run with the reason; with `fallback=True` (the default) a
choice is also refused when it leads into a pocket (fewer than OPEN_STATES states reachable from it: the
library has no backward step), and then a weighted A* towards the target (FALLBACK_WEIGHT,
FALLBACK_EXPANSIONS) supplies the next steps — all of its plan (re-planned if the target moves away from
the goal it was made for), each re-checked, none leading into a pocket — before the directional rule
resumes. While the target is inside an obstacle the robot heads for the nearest clear place (`Aim`), holds
there (stepping in place) and goes on when the target comes out; a target that stops inside one ends the
walk there.

Every decision stays within DECISION_BUDGET_S: a search not finished in what is left of it goes on at
the next decisions while the robot steps in place (a step to feet side by side that does not advance,
then in place, back and forth — each checked like any other), the search rooted at the state it will
stand in; if no such step is valid (there, or one step off its root) a search from where the robot stands
runs to its end at once. A search that finds no complete
plan within its expansions gives its best partial plan's first COMMIT_STEPS steps.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from safemotion.errors import InvalidInput
from safemotion.navigate.collision import corners, inflate, inside, nearest_clear_point
from safemotion.navigate.footsteps import (
    AStar,
    Move,
    Obstacles,
    Plan,
    StepSet,
    compose,
    invert,
    start_state,
    state_key,
    valid_moves,
)
from safemotion.navigate.scene import Scene
from safemotion.tasks.postures import placement, posture

FALLBACK_EXPANSIONS = 5000  # the short-horizon search's budget
DECISION_BUDGET_S = (
    1.4e-3  # s: a decision's time, the search's slice included (the rest of a decision: ≈ 0.3 ms)
)
MIN_SLICE_EXPANSIONS = (
    10  # a slice's floor, whatever the clock says (≈ 0.5 ms here): a slow machine still gets on
)
FALLBACK_WEIGHT = 3.0  # weighted A*: a sequence within 3 × the cheapest, found in ~1/10 of the expansions
COMMIT_STEPS = 6  # steps of a short-horizon plan taken before the directional rule resumes
OPEN_STATES = 16  # a step is taken only if this many states can be reached after it (`_escapes`): pockets
#   by an obstacle reach 6–12 (3 valid steps in a row, the check before, were fooled by stepping in place)


@dataclass
class Following:
    plan: Plan  # the steps taken (poses: loaded sole before each, then after the last)
    reached: bool
    reason: str  # why it stopped
    targets: list = field(default_factory=list)  # target (x, y) read before each step, then at the end
    fallbacks: int = 0  # times the short-horizon search took over
    waits: int = 0  # steps in place taken while a search went on
    decisions_s: list = field(default_factory=list)  # wall time of each step's decision (read, choose, check)
    held: bool = False  # the target stopped inside an obstacle: the robot stands at the nearest clear place


def robot_frame(steps: StepSet, pose: np.ndarray, name: str) -> np.ndarray:
    """(x, y, heading) of the robot standing in posture `name`, loaded sole at `pose`: the midpoint of the
    two sole origins, the mean of their yaws."""
    other = compose(pose, invert(placement(steps.robot, posture(name), steps.workspace)))
    heading = math.atan2(math.sin(pose[2]) + math.sin(other[2]), math.cos(pose[2]) + math.cos(other[2]))
    return np.array([(pose[0] + other[0]) / 2, (pose[1] + other[1]) / 2, heading])


def _bearing(frame: np.ndarray, point) -> float:
    return math.remainder(math.atan2(point[1] - frame[1], point[0] - frame[0]) - frame[2], 2 * math.pi)


def steer(frame: np.ndarray, target: np.ndarray, inflated: np.ndarray, look_m: float = 0.5) -> float:
    """ψ (rad, robot frame): the bearing to steer to (module docstring)."""
    theta = _bearing(frame, target)
    dist_target = math.hypot(target[0] - frame[0], target[1] - frame[1])
    best, psi = math.inf, theta
    for rect in inflated:
        c = corners(rect)
        d = np.hypot(c[:, 0] - frame[0], c[:, 1] - frame[1])
        near = np.argsort(d)[:3]
        if d[near[0]] > min(look_m, dist_target) or d[near[0]] >= best:
            continue
        a = sorted((_bearing(frame, c[i]) for i in near), reverse=True)
        if a[0] - a[2] > math.pi:  # the corners straddle the back: not in the way ahead
            continue
        if a[2] <= theta <= a[0]:
            best = d[near[0]]
            psi = a[0] if theta >= a[1] else a[2]
    return psi


def _choose(steps: StepSet, pose, name, psi: float, target) -> list[Move]:
    """The moves from posture `name`, best first: heading change nearest ψ, then progress to the target."""
    frame = robot_frame(steps, pose, name)
    ranked = []
    for move in steps.moves.get(name, []):
        landing = compose(pose, move.placement)
        after = robot_frame(steps, landing, move.end)
        turn = math.remainder(after[2] - frame[2], 2 * math.pi)
        progress = math.hypot(*(target - frame[:2])) - math.hypot(*(target - after[:2]))
        ranked.append((round(abs(math.remainder(psi - turn, 2 * math.pi)), 6), -progress, move.name, move))
    return [r[-1] for r in sorted(ranked)]


MAX_STEPS = 10_000  # steps a walk may take before giving up (each decision takes milliseconds)
DEFAULT_MAX_STEPS = 200


class Decider:
    """A follower's decisions, one per step (module docstring): the next step of a queued short-horizon plan,
    of a search going on while the robot steps in place, or the directional rule's checked choice. Poses are
    (x m, y m, yaw rad) of the loaded sole in the scene's frame; `reason` says why no step was found."""

    def __init__(self, steps: StepSet, scene: Scene, obstacles: Obstacles, fallback: bool):
        self.steps, self.scene, self.obstacles, self.fallback = steps, scene, obstacles, fallback
        self.pending = None  # (search, its root (pose, posture), its goal): a search going on meanwhile
        self.queued: list[Move] = []  # the rest of a short-horizon plan
        self.queued_goal = None  # the target it was made for
        self.fallbacks = self.waits = 0  # times the search took over; steps in place taken while it went on
        self.reason = ""

    def next_move(
        self, pose: np.ndarray, name: str, target: np.ndarray, tick: float, taken: int
    ) -> Move | None:
        """The step to take from (pose, posture `name`) after `taken` steps, the target at `target` (m), the
        decision begun at perf_counter `tick`; None when there is none (see `reason`)."""
        move = None
        if self.pending is not None and np.hypot(*(target - self.pending[2])) > self.scene.tolerance_m:
            self.pending = None  # its goal is stale: a new search below
            self.queued = []
        if self.pending is not None:
            move = self._take(_continue(self.steps, self.obstacles, self.pending, pose, name, tick))
            if move is None:
                return self._stop(f"step {taken + 1}: no valid step (the short-horizon search found none)")
        elif self.queued and np.hypot(*(target - self.queued_goal)) > self.scene.tolerance_m:
            # the target moved away from the goal the queued plan was made for: re-plan now, from here (the
            # directional rule is what failed in this neighbourhood; resuming it can walk into a pocket)
            move = self._take(_search(self.steps, self.scene, self.obstacles, pose, name, target, tick))
        elif self.queued:
            move = self.queued.pop(0)
        if move is None:
            return self._directional(pose, name, target, tick, taken)
        if not valid_moves(self.steps, self.obstacles, pose, name)[self.steps.moves[name].index(move)]:
            # planned from where the robot was to stand, it is not valid where it stands (physics in the loop)
            self.pending, self.queued = None, []
            return self._directional(pose, name, target, tick, taken)
        return move

    def _directional(
        self, pose: np.ndarray, name: str, target: np.ndarray, tick: float, taken: int
    ) -> Move | None:
        """The directional rule's step if it is valid (and, with the fallback, no dead end); otherwise the
        short-horizon search's first step, or without the fallback None."""
        steps, obstacles = self.steps, self.obstacles
        psi = steer(robot_frame(steps, pose, name), target, obstacles.rects)
        move = _choose(steps, pose, name, psi, target)[0]
        ok = valid_moves(steps, obstacles, pose, name)[steps.moves[name].index(move)]
        if ok and self.fallback:  # not a dead end
            ok = _escapes(steps, obstacles, compose(pose, move.placement), move.end)
        if ok:
            return move
        if not self.fallback:
            return self._stop(
                f"step {taken + 1} ({move.name}) chosen by the directional rule touches an obstacle"
            )
        self.fallbacks += 1
        move = self._take(_search(steps, self.scene, obstacles, pose, name, target, tick))
        if move is None:
            return self._stop(f"step {taken + 1}: no valid step (the short-horizon search found none)")
        return move

    def hold(self, pose: np.ndarray, name: str, goal: np.ndarray) -> Move | None:
        """A step that keeps the robot where it is (in place if it can, else the valid step out of any
        pocket that lands nearest `goal`), or None; the plans made for elsewhere are dropped."""
        self.pending, self.queued = None, []
        steps, obstacles = self.steps, self.obstacles
        move = _wait_move(steps, obstacles, pose, name)
        if move is not None:
            return move
        ranked = []
        for m, fine in zip(steps.moves.get(name, []), valid_moves(steps, obstacles, pose, name)):
            landing = compose(pose, m.placement)
            if fine and _escapes(steps, obstacles, landing, m.end):
                ranked.append((math.hypot(*(goal - landing[:2])), m.name, m))
        return min(ranked)[-1] if ranked else None

    def _take(self, decision: tuple) -> Move | None:
        """The move of a search's decision (`_search`, `_continue`), its search state kept."""
        move, self.pending, self.queued, self.queued_goal = decision
        self.waits += self.pending is not None
        return move

    def _stop(self, reason: str) -> None:
        """No step: why (`return self._stop(...)` gives the None)."""
        self.reason = reason


def follow(
    steps: StepSet,
    scene: Scene,
    fallback: bool = True,
    max_steps: int = DEFAULT_MAX_STEPS,
    carry=None,
) -> Following:
    """Walk towards the scene's target (moving: `scene.target`, or a fixed `scene.goal`) by the directional
    rule (module docstring) until a sole origin is within its tolerance, or stop with the reason. While the
    target is inside an obstacle (inflated by the margin) the robot heads for the nearest place a sole can
    stand at any yaw (`Aim`), steps in place there, and goes on when the target comes out; a target that
    stops inside one ends the walk there (`held`). `carry(pose, move)`: carries each step out and returns
    where the landed sole actually is (the physics in the loop, `safemotion.simulate.loop.Carrier`); None:
    where the plan puts it."""
    if scene.target is None and scene.goal is None:
        raise InvalidInput("following needs a scene with a 'target' path or a 'goal'")
    t0 = time.perf_counter()
    aim = Aim(steps, scene)
    obstacles = Obstacles(scene, max(steps.local_reach.values()))
    pose, name = start_state(steps, scene)
    if fallback:
        steps.cost_to_go(scene.tolerance_m)  # the search's table, loaded once before the first decision
    decider = Decider(steps, scene, obstacles, fallback)
    moves, poses, targets, t, cost = [], [pose], [], 0.0, 0.0
    reason, reached, held = f"no target within {max_steps} steps", False, False
    decisions = []
    for _ in range(max_steps + 1):
        tick = time.perf_counter()
        target = aim.target(t)
        targets.append(target)
        goal = aim.goal(target)
        off = sole_distance(steps, pose, name, goal)
        if off <= scene.tolerance_m and goal is target:
            reached, reason = True, "target reached"
            break
        # the target is inside an obstacle: near enough its stand-in, the robot holds (no need to chase it)
        near = goal is not target and off <= scene.tolerance_m + aim.standoff_m
        if near and aim.still(t):
            held = True
            reason = f"the target stopped inside an obstacle: standing at the nearest clear place {_xy(goal)}"
            break
        if len(moves) == max_steps:
            break
        move = decider.hold(pose, name, goal) if near else None
        move = move or decider.next_move(pose, name, goal, tick, len(moves))
        if move is None and not aim.still(t):  # nowhere to go from here for now: wait for the target
            move = decider.hold(pose, name, goal)
        if move is None:
            reason = decider.reason
            break
        decisions.append(time.perf_counter() - tick)
        landing = carry(pose, move) if carry is not None else compose(pose, move.placement)
        moves.append(move)
        poses.append(landing)
        pose, name, t, cost = landing, move.end, t + move.duration_s, cost + move.cost
    method = "directional" + (" + short-horizon A*" if fallback else "")
    plan = Plan(moves, poses, cost, method, len(moves), time.perf_counter() - t0)
    return Following(plan, reached, reason, targets, decider.fallbacks, decider.waits, decisions, held)


class Aim:
    """Where the follower heads: the target (re-read at the walking time), or, while it is inside an
    obstacle inflated by the margin, the nearest point at least a sole's circumscribed radius (about its
    origin, the larger foot's) from every inflated obstacle — a sole standing there at any yaw is clear."""

    def __init__(self, steps: StepSet, scene: Scene):
        self.scene = scene
        radius = max(math.hypot(abs(cx) + hl, abs(cy) + hw) for cx, cy, hl, hw in steps.soles.values())
        self.rects = scene.inflated
        self.clear = inflate(self.rects, radius)
        self.standoff_m = 0.5 * min(steps.local_reach.values())  # within this of the clear place, hold

    def target(self, t: float) -> np.ndarray:
        sc = self.scene
        return sc.target.at(t) if sc.target is not None else np.asarray(sc.goal, float)

    def still(self, t: float) -> bool:
        """Whether the target has stopped for good at walking time `t` (s)."""
        return self.scene.target is None or t >= self.scene.target.times[-1]

    def goal(self, target: np.ndarray) -> np.ndarray:
        """`target` itself when it is clear, else the nearest clear place (a new array)."""
        if not len(self.rects) or not inside(target, self.rects)[0]:
            return target
        return nearest_clear_point(target, self.clear)


def sole_distance(steps: StepSet, pose, name: str, point) -> float:
    """m from `point` to the nearer of the two sole origins (the loaded one at `pose`, posture `name`)."""
    other = compose(pose, invert(placement(steps.robot, posture(name), steps.workspace)))
    return min(math.hypot(*(point - pose[:2])), math.hypot(*(point - other[:2])))


def _xy(point) -> str:
    return f"({point[0]:.3f}, {point[1]:.3f}) m"


def _escapes(steps: StepSet, obstacles: Obstacles, pose, name) -> bool:
    """Whether standing at (pose, posture `name`) is not a pocket: at least OPEN_STATES distinct states can
    be reached from it by valid steps (the library has no backward step, so a pocket is only seen from
    inside; stepping in place alone reaches two)."""
    seen, todo = {state_key(pose, name)}, [(np.asarray(pose, float), name)]
    while todo and len(seen) < OPEN_STATES:
        p, n = todo.pop(0)
        for move, fine in zip(steps.moves.get(n, []), valid_moves(steps, obstacles, p, n)):
            q = compose(p, move.placement)
            key = state_key(q, move.end)
            if fine and key not in seen:
                seen.add(key)
                todo.append((q, move.end))
    return len(seen) >= OPEN_STATES


def _at(pose, name: str, root: tuple) -> bool:
    """Whether (pose, posture `name`) is the state `root` (pose, posture): the same posture, within 5 mm and
    0.5° (a robot in physics lands a fraction of a millimetre off its plan)."""
    p, n = root
    return n == name and math.hypot(pose[0] - p[0], pose[1] - p[1]) <= 5e-3 and abs(
        math.remainder(pose[2] - p[2], 2 * math.pi)
    ) <= math.radians(0.5)


def _local(scene: Scene, pose, name, target) -> Scene:
    return replace(
        scene,
        start=tuple(float(v) for v in pose),
        start_posture=name,
        support=posture(name).placed,
        goal=(float(target[0]), float(target[1])),
        target=None,
    )


def _wait_move(steps: StepSet, obstacles: Obstacles, pose, name, ahead: int = 1) -> Move | None:
    """The valid move that does not advance (to feet side by side: no forward displacement, no turn) after
    which `ahead` more such moves are valid in turn (stepping in place must not walk into a dead end), or
    None."""
    for move, fine in zip(steps.moves.get(name, []), valid_moves(steps, obstacles, pose, name)):
        if (
            fine
            and move.end in steps.moves
            and abs(move.placement[0]) < 1e-12
            and abs(move.placement[2]) < 1e-12
        ):
            if ahead == 0 or _wait_move(steps, obstacles, compose(pose, move.placement), move.end, ahead - 1):
                return move
    return None


def _finish(steps: StepSet, obstacles: Obstacles, plan: Plan | None) -> list[Move]:
    """The steps to queue: all of a complete plan, the first COMMIT_STEPS of a partial one — either cut back
    to its last state that is not a pocket (`_escapes`; a moving target may lead a search into one) —;
    none of none."""
    if plan is None:
        return []
    moves = plan.moves if not plan.method.endswith("(partial)") else plan.moves[:COMMIT_STEPS]
    while moves and not _escapes(steps, obstacles, plan.poses[len(moves)], moves[-1].end):
        moves = moves[:-1]
    return list(moves)


def _search(steps, scene, obstacles, pose, name, target, tick):
    """A search from here within the decision's budget → (move, None, rest of the plan, goal); not
    finished → (the wait move, (the scene of a search rooted where it lands, that root, goal), [], None);
    no wait move → the search run to its end. (None, …) when no plan exists."""
    search = AStar(steps, _local(scene, pose, name, target), FALLBACK_WEIGHT, obstacles=obstacles)
    plan = search.run(
        max(DECISION_BUDGET_S * 0.6 - (time.perf_counter() - tick), 0.0),
        FALLBACK_EXPANSIONS,
        MIN_SLICE_EXPANSIONS,
    )
    if plan is None and not search.exhausted and search.expansions < FALLBACK_EXPANSIONS:
        wait = _wait_move(steps, obstacles, pose, name, ahead=2)  # there, then back and forth
        if wait is not None:
            root = (
                compose(pose, wait.placement),
                wait.end,
            )  # the search from there starts at the next decision
            return wait, (_local(scene, *root, target), root, target), [], None
        plan = search.run(None, FALLBACK_EXPANSIONS)
    queued = _finish(steps, obstacles, plan or search.partial())
    return (queued.pop(0) if queued else None), None, queued, target


def _continue(steps, obstacles, pending, pose, name, tick):
    """One decision while a search goes on: its next slice; at its root with its plan, the plan's first
    step; otherwise a step in place (back to the root every second step)."""
    search, root, goal = pending
    if not isinstance(search, AStar):  # its scene: the search starts now
        search = AStar(steps, search, FALLBACK_WEIGHT, obstacles=obstacles)
        pending = (search, root, goal)
    plan = search.run(
        max(DECISION_BUDGET_S - (time.perf_counter() - tick), 0.0), FALLBACK_EXPANSIONS, MIN_SLICE_EXPANSIONS
    )
    done = plan is not None or search.exhausted or search.expansions >= FALLBACK_EXPANSIONS
    if done and _at(pose, name, root):
        queued = _finish(steps, obstacles, plan or search.partial())
        return (queued.pop(0) if queued else None), None, queued, goal
    wait = _wait_move(steps, obstacles, pose, name)
    if (
        wait is None
    ):  # off the root with no step in place (its swept foot meets an obstacle): search from here
        search = AStar(steps, _local(search.scene, pose, name, goal), FALLBACK_WEIGHT, obstacles=obstacles)
        queued = _finish(steps, obstacles, search.run(None, FALLBACK_EXPANSIONS) or search.partial())
        return (queued.pop(0) if queued else None), None, queued, goal
    return wait, pending, [], None
