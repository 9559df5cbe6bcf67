"""A footstep plan's output folder: footsteps.json, walk.json, footsteps.png, summary.md and (unless told
not to) report.html — what `safemotion walk` and `follow` write."""

from __future__ import annotations

import math
from pathlib import Path

from safemotion.io import write_document, write_text
from safemotion.navigate.footsteps import Plan, StepSet, footsteps_dict
from safemotion.navigate.scene import Scene
from safemotion.navigate.walk import ground_paths, walk_dict
from safemotion.output import final
from safemotion.report.footsteps import plot_footsteps
from safemotion.robot.load import Robot


def plan_summary(footsteps: dict, plan: Plan, scene_label: str) -> str:
    """summary.md of a footstep plan: its cost, how it was found and one table row per step (world frame)."""
    lines = [
        f"# Footstep plan: {len(plan.moves)} steps, cost {plan.cost:.4f}",
        "",
        f"method {plan.method}, {plan.expansions} nodes expanded, {plan.seconds * 1e3:.1f} ms; walking time "
        f"{footsteps['duration_s']:.3f} s; scene {scene_label}",
        "",
        "| # | step | support | landing x (m) | landing y (m) | yaw (°) | t_start (s) | t_end (s) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for i, st in enumerate(footsteps["steps"], 1):
        x, y, yaw = st["landing_pose"]
        lines.append(
            f"| {i} | {st['step']} | {st['support']} | {x:.4f} | {y:.4f} | {math.degrees(yaw):.1f} | "
            f"{st['t_start']:.3f} | {st['t_end']:.3f} |"
        )
    return "\n".join(lines) + "\n"


def write_footstep_plan(
    robot: Robot,
    steps: StepSet,
    scene: Scene,
    plan: Plan,
    out: str | Path,
    scene_label: str,
    extra: dict | None = None,
    html: bool = True,
) -> list[str]:
    """Write the plan's files into `out` (each atomically); `extra`: fields added to footsteps.json (a
    followed target's path under "targets" is drawn). Returns the lines `safemotion walk` prints."""
    footsteps = {**footsteps_dict(steps, scene, plan), **(extra or {})}
    lines = (
        [] if plan.moves else ["footsteps  the start is already within the goal's tolerance: no step to take"]
    )
    walk = walk_dict(steps, scene, plan)
    walk["footsteps"] = footsteps
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_document(out / "footsteps.json", "footsteps", footsteps)
    write_document(out / "walk.json", "walk", walk)
    plot = plot_footsteps(
        steps,
        scene,
        plan,
        out / "footsteps.png",
        paths=ground_paths(robot, walk) if plan.moves else None,
        targets=(extra or {}).get("targets"),
    )
    write_text(out / "summary.md", plan_summary(footsteps, plan, scene_label))
    lines.append(
        f"footsteps  {len(plan.moves)} steps, cost {plan.cost:.4f} ({plan.method}, {plan.expansions} "
        f"expansions, {plan.seconds * 1e3:.1f} ms)"
    )
    lines.append(
        f"files      {final(out / 'footsteps.json')}, {final(out / 'walk.json')}, {final(plot)}, "
        f"{final(out / 'summary.md')}"
    )
    if plan.moves and html:
        from safemotion.report.report import report_walk_file

        lines.append(f"report     {final(report_walk_file(robot, walk, out, out)['report'])}")
    return lines
