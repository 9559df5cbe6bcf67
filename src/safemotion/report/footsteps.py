"""Plot of a footstep plan (like the thesis's Figs 6.7, 6.9, 6.12): obstacles and their safety margin,
each landing footprint, the swing soles' swept footprints, the start and the goal (world frame, m)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402

from safemotion.navigate.collision import corners  # noqa: E402
from safemotion.report.plots import save_figure  # noqa: E402

FOOT_COLOURS = {"right": "tab:red", "left": "tab:blue"}


def _draw_obstacles(ax, scene) -> None:
    """Each obstacle filled grey, its margin-inflated outline dashed (world frame, m)."""
    for rect, grown in zip(scene.obstacles, scene.inflated):
        ax.add_patch(Polygon(corners(grown), closed=True, fill=False, ls="--", ec="0.4", lw=0.8))
        ax.add_patch(Polygon(corners(rect), closed=True, fc="0.55", ec="0.2"))


def _draw_start(ax, steps, scene) -> None:
    """Outlines of the two soles at the start: the support's at `scene.start`, the other's placed by the
    start posture (default: feet side by side)."""
    from safemotion.navigate.footsteps import compose, invert
    from safemotion.tasks.postures import placement, posture

    name = scene.start_posture or ("L4" if scene.support == "right" else "R4")
    p = posture(name)
    start = np.asarray(scene.start, float)
    other = compose(start, invert(placement(steps.robot, p, steps.workspace)))
    for foot, pose in ((scene.support, start), (p.support, other)):
        ax.add_patch(
            Polygon(corners(steps.footprint(foot, pose)), closed=True, fc="none", ec=FOOT_COLOURS[foot], lw=2)
        )


def _draw_steps(ax, steps, plan) -> None:
    """Each step's swept swing footprints (faint) and its landing footprint, numbered from 1."""
    for i, (move, pose, landing) in enumerate(zip(plan.moves, plan.poses, plan.poses[1:])):
        for r in steps.swept_world(move, pose):
            ax.add_patch(
                Polygon(corners(r), closed=True, fc=FOOT_COLOURS[move.landed], alpha=0.03, ec="none")
            )
        ax.add_patch(
            Polygon(
                corners(steps.footprint(move.landed, landing)),
                closed=True,
                fc=FOOT_COLOURS[move.landed],
                alpha=0.35,
                ec=FOOT_COLOURS[move.landed],
            )
        )
        ax.text(landing[0], landing[1], str(i + 1), fontsize=7, ha="center", va="center")


def _draw_goal(ax, scene, targets, paths: dict | None) -> None:
    """The goal and its tolerance circle, or the target's path and where it was read; the planned ZMP and
    CoM on the ground when `paths` is given (world frame, m)."""
    if scene.goal is not None:
        ax.add_patch(Circle(scene.goal, scene.tolerance_m, fc="tab:green", alpha=0.3, ec="tab:green"))
        ax.plot(*scene.goal, "x", color="tab:green")
    if scene.target is not None:
        ax.plot(
            scene.target.points[:, 0],
            scene.target.points[:, 1],
            "-",
            color="tab:green",
            lw=1,
            label="target path",
        )
    if targets is not None and len(targets):
        tg = np.asarray(targets, float)
        ax.plot(tg[:, 0], tg[:, 1], ".", color="tab:green", ms=4, label="target, read before each step")
    if paths is not None:
        ax.plot(paths["zmp"][:, 0], paths["zmp"][:, 1], "-", color="tab:orange", lw=0.8, label="planned ZMP")
        ax.plot(paths["com"][:, 0], paths["com"][:, 1], "-", color="k", lw=1.2, label="planned CoM")


def _finish_axes(ax, plan, title: str) -> None:
    """Equal axes in metres (world frame), grid, legend and the title (default: the plan's summary)."""
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x (m, world)")
    ax.set_ylabel("y (m, world)")
    ax.grid(alpha=0.3)
    ax.plot([], [], "s", color=FOOT_COLOURS["right"], alpha=0.5, label="right sole")
    ax.plot([], [], "s", color=FOOT_COLOURS["left"], alpha=0.5, label="left sole")
    ax.plot([], [], "s", color="0.55", label="obstacle (dashed: + margin)")
    ax.legend(fontsize=8, loc="best")
    ax.set_title(
        title
        or f"{len(plan.moves)} steps, cost {plan.cost:.2f} ({plan.method}, {plan.expansions} "
        f"expansions, {plan.seconds * 1e3:.0f} ms)\nshaded: the swings' certified swept footprints",
        fontsize=10,
    )


def plot_footsteps(
    steps, scene, plan, path: Path, title: str = "", paths: dict | None = None, targets=None
) -> Path:
    """Top view of `plan` (a `navigate.footsteps.Plan`) in `scene`; `paths` ({"com", "zmp"}: (n, 2) m,
        world, `navigate.walk.ground_paths`) adds the planned CoM and ZMP on the ground; `targets` (n, 2) the
    positions a followed target had when each step was chosen."""
    fig, ax = plt.subplots(figsize=(9, 7))
    _draw_obstacles(ax, scene)
    _draw_start(ax, steps, scene)
    _draw_steps(ax, steps, plan)
    _draw_goal(ax, scene, targets, paths)
    _finish_axes(ax, plan, title)
    return save_figure(fig, path)


def plot_walk_timeline(robot, walk: dict, path: Path) -> Path:
    """The planned CoM and ZMP of a whole walk file against time (world x and y, m), step boundaries
    dashed."""
    from safemotion.navigate.walk import ground_paths

    g = ground_paths(robot, walk)
    fig, axes = plt.subplots(2, 1, figsize=(10, 5), sharex=True)
    for k, (ax, axis) in enumerate(zip(axes, "xy")):
        ax.plot(g["t"], g["zmp"][:, k], color="tab:orange", lw=0.8, label="planned ZMP")
        ax.plot(g["t"], g["com"][:, k], color="k", lw=1.2, label="planned CoM")
        for st in walk["footsteps"]["steps"]:
            ax.axvline(st["t_end"], color="0.6", ls="--", lw=0.6)
        ax.set_ylabel(f"{axis} (m, world)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("time (s); dashed: end of each step (swing + transfer)")
    fig.suptitle(f"walk of {len(walk['steps'])} steps: CoM and ZMP on the ground", fontsize=10)
    return save_figure(fig, path)
