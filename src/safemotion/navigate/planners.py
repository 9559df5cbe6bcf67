"""The footstep planners by name, and the library they plan with: what `safemotion walk` and `follow` run."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from safemotion.certify.constraints import DEFAULT_SAFETY, Safety
from safemotion.errors import InfeasibleTask, SafeMotionError
from safemotion.library.store import Library
from safemotion.navigate.follow import DEFAULT_MAX_STEPS, Following, follow
from safemotion.navigate.footsteps import (
    DEFAULT_EXPANSIONS,
    DEFAULT_TREE_DEPTH,
    Plan,
    StepSet,
    astar,
    tree_search,
)
from safemotion.navigate.scene import Scene, load_scene
from safemotion.robot.load import Robot, robot_from_description

WALK_METHODS = ("astar", "mha", "tree", "directional")
MHA_BOUND = 2.0  # `mha`'s default suboptimality bound when no --weight > 1 is given


@dataclass(frozen=True)
class Walking:
    """A scene and the certified steps to cross it: the library's robot, the step set (its demoted steps
    left out, listed in `demoted`)."""

    robot: Robot
    scene: Scene
    steps: StepSet
    demoted: tuple[str, ...]


def walking(scene_path: str | Path, library: str | Path, safety: Safety = DEFAULT_SAFETY) -> Walking:
    """The scene at `scene_path` with the step library `library`, refused if they are for different robots
    or the library keeps less headroom than `safety`."""
    robot = robot_from_description(Library.load(library).index["robot"])
    scene = load_scene(scene_path)
    if scene.robot != robot.name:
        raise SafeMotionError(f"the scene is for robot {scene.robot!r}, the library for {robot.name!r}")
    lib = Library.load(library, robot)
    lib.require(safety)
    return Walking(robot, scene, StepSet(robot, lib), tuple(lib.demoted))


def plan_footsteps(
    steps: StepSet,
    scene: Scene,
    method: str = "astar",
    *,
    weight: float = 1.0,
    max_expansions: int = DEFAULT_EXPANSIONS,
    deadline_s: float | None = None,
    depth: int = DEFAULT_TREE_DEPTH,
    max_steps: int = DEFAULT_MAX_STEPS,
) -> Plan:
    """Footsteps to the scene's goal by `method`: astar (cost ≤ weight × optimal), mha (obstacle-aware
    multi-heuristic A*, cost ≤ weight × optimal, weight 1 meaning MHA_BOUND), tree (the thesis's exhaustive
    tree to `depth`), directional (the thesis's step-by-step rule with our short-horizon fallback)."""
    if method == "tree":
        return tree_search(steps, scene, depth=depth)
    if method == "directional":
        if scene.goal is None:
            raise SafeMotionError(
                "--method directional needs a scene with a 'goal' (a moving target: `follow`)"
            )
        run = follow(steps, scene, fallback=True, max_steps=max_steps)
        if not run.reached:
            raise InfeasibleTask(f"the directional rule did not reach the goal: {run.reason}")
        return run.plan
    if method == "mha":
        from safemotion.navigate.mha import GUIDE_FACTOR, mha_star

        bound = weight if weight > 1.0 else MHA_BOUND
        w2 = min(GUIDE_FACTOR, bound)
        return mha_star(
            steps, scene, w1=bound / w2, w2=w2, max_expansions=max_expansions, deadline_s=deadline_s
        )
    if method != "astar":
        raise SafeMotionError(
            f"unknown footstep method {method!r}: expected one of {', '.join(WALK_METHODS)}"
        )
    return astar(steps, scene, weight=weight, max_expansions=max_expansions, deadline_s=deadline_s)


def follow_target(
    steps: StepSet, scene: Scene, plain: bool = False, max_steps: int = DEFAULT_MAX_STEPS, carry=None
) -> Following:
    """Follow the scene's (moving) target step by step; refused (InfeasibleTask) when it is not reached.
    `plain`: the thesis's rule alone, no short-horizon search when a chosen step would collide. A target
    that stops inside an obstacle ends the walk at the nearest clear place (`Following.held`), not refused.
    `carry`: see `follow` (the physics in the loop)."""
    run = follow(steps, scene, fallback=not plain, max_steps=max_steps, carry=carry)
    if not (run.reached or run.held):
        raise InfeasibleTask(f"the target was not reached after {len(run.plan.moves)} steps: {run.reason}")
    return run
