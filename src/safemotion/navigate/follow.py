"""Directional following of a (possibly moving) target, step by step (SPEC §6.4, thesis §6.4).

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
choice is also refused when no valid step could follow it (a dead end: the library has no backward
step), and then a short-horizon weighted A* towards the target (FALLBACK_WEIGHT, FALLBACK_EXPANSIONS, its best
partial plan if it does not get there) supplies the next steps — all of a complete plan (re-planned if the target moves
away from the goal it was made for), COMMIT_STEPS of a partial one, each re-checked — before the
directional rule resumes.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from safemotion.errors import InfeasibleTask, InvalidInput
from safemotion.navigate.collision import corners
from safemotion.navigate.footsteps import (Move, Obstacles, Plan, StepSet, astar, compose, invert, start_state,
                                           valid_moves)
from safemotion.navigate.scene import Scene
from safemotion.tasks.postures import placement, posture

FALLBACK_EXPANSIONS = 5000  # the short-horizon search's budget
FALLBACK_WEIGHT = 3.0  # weighted A*: a sequence within 3 × the cheapest, found in ~1/10 of the expansions
COMMIT_STEPS = 6  # steps of a short-horizon plan taken before the directional rule resumes


@dataclass
class Following:
    plan: Plan  # the steps taken (poses: loaded sole before each, then after the last)
    reached: bool
    reason: str  # why it stopped
    targets: list = field(default_factory=list)  # target (x, y) read before each step, then at the end
    fallbacks: int = 0  # times the short-horizon search took over
    decisions_s: list = field(default_factory=list)  # wall time of each step's decision (read, choose, check)


def robot_frame(steps: StepSet, pose: np.ndarray, name: str) -> np.ndarray:
    """(x, y, heading) of the robot standing in posture `name`, loaded sole at `pose`: the midpoint of the
    two sole origins, the mean of their yaws."""
    other = compose(pose, invert(placement(steps.robot, posture(name))))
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


def follow(steps: StepSet, scene: Scene, fallback: bool = True, max_steps: int = 200) -> Following:
    """Walk towards the scene's target (moving: `scene.target`, or a fixed `scene.goal`) by the directional
    rule (module docstring) until a sole origin is within its tolerance, or stop with the reason."""
    if scene.target is None and scene.goal is None:
        raise InvalidInput("following needs a scene with a 'target' path or a 'goal'")
    t0 = time.perf_counter()
    at = (lambda t: scene.target.at(t)) if scene.target is not None else (lambda t: np.asarray(scene.goal, float))
    obstacles = Obstacles(scene, max(steps.local_reach.values()))
    pose, name = start_state(steps, scene)
    if fallback:
        steps.cost_to_go(scene.tolerance_m)  # the search's table, loaded once before the first decision
    moves, poses, targets, t, cost, fallbacks = [], [pose], [], 0.0, 0.0, 0
    reason, reached, queued, queued_goal = f"no target within {max_steps} steps", False, [], None
    decisions = []
    for _ in range(max_steps + 1):
        tick = time.perf_counter()
        target = at(t)
        targets.append(target)
        other = compose(pose, invert(placement(steps.robot, posture(name))))
        if min(math.hypot(*(target - pose[:2])), math.hypot(*(target - other[:2]))) <= scene.tolerance_m:
            reached, reason = True, "target reached"
            break
        if len(moves) == max_steps:
            break
        if queued and np.hypot(*(target - queued_goal)) > scene.tolerance_m:
            # the target moved away from the goal the queued plan was made for: re-plan now, from here (the
            # directional rule is what failed in this neighbourhood; resuming it can walk into a pocket)
            queued, queued_goal = _short_horizon(steps, scene, pose, name, target), target
        if queued:
            move = queued.pop(0)
        else:
            psi = steer(robot_frame(steps, pose, name), target, obstacles.rects)
            move = _choose(steps, pose, name, psi, target)[0]
        landing = compose(pose, move.placement)
        ok = valid_moves(steps, obstacles, pose, name)[steps.moves[name].index(move)]
        if ok and fallback:  # not a dead end
            ok = move.end in steps.moves and any(valid_moves(steps, obstacles, landing, move.end))
        if not ok:
            if not fallback:
                reason = f"step {len(moves) + 1} ({move.name}) chosen by the directional rule touches an obstacle"
                break
            queued, queued_goal = _short_horizon(steps, scene, pose, name, target), target
            if not queued:
                reason = f"step {len(moves) + 1}: no valid step (the short-horizon search found none)"
                break
            fallbacks += 1
            move = queued.pop(0)
            landing = compose(pose, move.placement)
        moves.append(move)
        poses.append(landing)
        pose, name, t, cost = landing, move.end, t + move.duration_s, cost + move.cost
        decisions.append(time.perf_counter() - tick)
    method = "directional" + (" + short-horizon A*" if fallback else "")
    plan = Plan(moves, poses, cost, method, len(moves), time.perf_counter() - t0)
    return Following(plan, reached, reason, targets, fallbacks, decisions)


def _short_horizon(steps: StepSet, scene: Scene, pose, name, target) -> list[Move]:
    """The steps of a weighted A* plan from here to `target`; of its best partial plan, the first
    COMMIT_STEPS."""
    local = replace(scene, start=tuple(float(v) for v in pose), start_posture=name,
                    support=posture(name).placed, goal=(float(target[0]), float(target[1])), target=None)
    try:
        plan = astar(steps, local, weight=FALLBACK_WEIGHT, max_expansions=FALLBACK_EXPANSIONS, partial=True)
    except InfeasibleTask:
        return []
    return plan.moves if not plan.method.endswith("(partial)") else plan.moves[:COMMIT_STEPS]
