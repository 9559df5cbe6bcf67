"""Open loop against MuJoCo in the loop (issue 28 item 6), HOAP-3's step library: the same scene walked
(a) as planned, replayed open loop — each landing measured against the world pose the plan gave it — and
(b) with each next step planned from the simulated support sole's pose (`safemotion walk --in-the-loop`),
each landing against the pose planned from there. The follower likewise on its two scenes.

    python benchmarks/walk_in_loop.py        (≈ 3 min; writes benchmarks/results/walk_in_loop.md)

Landings: the swing sole's horizontal distance from its planned world pose at the swing's end (mm). Final:
the last landed sole's distance from the goal (simulated; the scenes' tolerance: 5 cm and 3 cm). Pushed: 1 N·s
sideways (+y) on the pelvis over 50 ms from t = 3 s. Slip: while the sole carries ≥ 5 % of the weight,
world frame. Physics: MuJoCo, 0.1 ms steps, torques clipped at the limits, 1 s hold at the end."""

from __future__ import annotations

import math
import platform
import time
from pathlib import Path

import numpy as np
from _results import write_result

import safemotion as sm
from safemotion.library.store import Library
from safemotion.navigate.follow import follow
from safemotion.navigate.footsteps import StepSet, compose
from safemotion.navigate.planners import plan_footsteps
from safemotion.navigate.scene import load_scene, scene_from_dict
from safemotion.navigate.walk import walk_dict, walk_motions, walk_placements
from safemotion.robot.registry import bundled
from safemotion.simulate.loop import Carrier, walk_in_loop
from safemotion.simulate.replay import Push, Replay

PUSH = Push(at_s=3.0, impulse_ns=1.0, direction_deg=90.0, duration_s=0.05)  # sideways, on the pelvis
EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
STRAIGHT = {
    "format": "safemotion.scene/1",
    "robot": "hoap3",
    "start": {"support": "right", "x": 0.0, "y": 0.0, "yaw_deg": 0.0},
    "goal": {"x": 1.0, "y": 0.0, "tolerance_m": 0.03},
    "obstacles": [],
    "margin_m": 0.01,
}


def replayed(replay: Replay, steps: StepSet, scene, plan, in_loop: bool, push: Push | None = None):
    d = walk_dict(steps, scene, plan)
    motions, origin = walk_motions(d)
    sim = replay.run(motions, placements=walk_placements(d) if in_loop else None, push=push)
    last = plan.moves[-1].landed
    end = compose(origin, np.r_[sim.series[f"xy_{last}"][-1], sim.series[f"yaw_{last}"][-1]])
    return sim, end


def row(label: str, how: str, plan, sim, end, goal, seconds: float, extra: str = "") -> str:
    errors = [x["error_mm"] for x in sim.landings]
    final = math.hypot(end[0] - goal[0], end[1] - goal[1]) * 1e3 if goal is not None else float("nan")
    return (
        f"| {label} | {how} | {len(plan.moves)} | {max(errors):.2f} | {errors[-1]:.2f} | {final:.1f} | "
        f"{sim.loaded_slip_max_mm:.2f} | {sim.torque_ratio_max:.3f} | {'yes' if sim.fell else 'no'} | "
        f"{seconds:.1f} | {extra} |"
    )


def walks(robot, steps, replay) -> list[str]:
    rows = []
    obstacles = load_scene(EXAMPLES / "scene_obstacles.json")
    for label, scene, push in (
        ("straight 1 m", scene_from_dict(STRAIGHT), None),
        ("scene_obstacles", obstacles, None),
        ("scene_obstacles, pushed", obstacles, PUSH),
    ):
        t = time.perf_counter()
        plan = plan_footsteps(steps, scene, "astar")
        sim, end = replayed(replay, steps, scene, plan, False, push)
        rows.append(row(label, "open loop", plan, sim, end, scene.goal, time.perf_counter() - t))
        print(rows[-1], flush=True)
        t = time.perf_counter()
        lw = walk_in_loop(steps, scene, replay, push=push)
        sim, end = replayed(replay, steps, scene, lw.plan, True, push)
        same = np.allclose([x["error_mm"] for x in sim.landings], lw.carrier.landing_errors_mm, atol=1e-6)
        rows.append(
            row(
                label,
                "in the loop",
                lw.plan,
                sim,
                end,
                scene.goal,
                time.perf_counter() - t,
                f"{lw.replans} plans; replay = loop: {same}",
            )
        )
        print(rows[-1], flush=True)
    return rows


def follows(robot, steps, replay) -> list[str]:
    rows = []
    for name in ("scene_follow", "scene_cluttered", "scene_follow_obstacle"):
        scene = load_scene(EXAMPLES / f"{name}.json")
        for how in ("open loop", "in the loop"):
            t = time.perf_counter()
            carry = Carrier(steps, scene, replay) if how == "in the loop" else None
            run = follow(steps, scene, carry=carry)
            sim, end = replayed(replay, steps, scene, run.plan, in_loop=carry is not None)
            outcome = "reached" if run.reached else ("held" if run.held else run.reason)
            rows.append(row(name, how, run.plan, sim, end, run.targets[-1], time.perf_counter() - t, outcome))
            print(rows[-1], flush=True)
    return rows


def main() -> None:
    robot = sm.load_robot("hoap3")
    steps = StepSet(robot, Library.load(bundled("hoap3").step_library, robot))
    replay = Replay(robot)
    head = [
        f"CPU: {platform.processor() or platform.machine()} (2-core AMD EPYC VM); HOAP-3, its shipped step "
        "library; MuJoCo 0.1 ms, torques clipped. Landing: mm from the planned world pose at the swing's end "
        "(open loop: the plan's; in the loop: planned from the simulated support sole). Final: mm from the "
        "goal (following: the target's last position). Slip: mm while loaded (≥ 5 % of the weight), world. "
        "Pushed: 1 N·s sideways on the pelvis over 50 ms from t = 3 s.",
        "",
        "| walk | how | steps | landing max (mm) | last landing (mm) | final to goal (mm) | loaded slip (mm) "
        "| demand | fell | wall (s) | note |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    rows = walks(robot, steps, replay) + follows(robot, steps, replay)
    print(write_result("walk_in_loop", "\n".join(head + rows)))


if __name__ == "__main__":
    main()
