"""Footstep planning speed (docs/SPEC.md §6.3): rectangle tests per pair (batched); A* on ~30-step plans
among 10, 100 and 1,000 obstacles, optimal and weighted (cost ≤ w × optimal; median, 95th percentile, nodes
expanded, the cost against the optimum); following a moving target (time per decision); the thesis's tree
search by depth (exponential growth). Prints Markdown tables and writes benchmarks/results/navigate.md.
~5 min here."""

from __future__ import annotations

import math
import time
from functools import partial
from pathlib import Path

import numpy as np

import safemotion as sm
from safemotion.cli import default_library_path
from safemotion.errors import InfeasibleTask
from safemotion.library.store import Library
from safemotion.navigate import collision as C
from safemotion.navigate.footsteps import StepSet, astar, tree_search
from safemotion.navigate.mha import mha_star
from safemotion.navigate.scene import scene_from_dict


def per_pair_ns(f, a, b, repeat=5) -> float:
    f(a, b)
    best = math.inf
    for _ in range(repeat):
        t = time.perf_counter()
        f(a, b)
        best = min(best, time.perf_counter() - t)
    return best / (a.shape[0] * (b.shape[0] if f is not C._share_a_point else 1)) * 1e9


GOAL = (1.5, 0.3)  # ~30 steps


def search_row(steps, search, scenes, optimal: dict, is_optimal: bool) -> str:
    """Table cells of one search over `scenes`: solved, steps, nodes, median and p95 time, worst cost ratio
    against `optimal` (scene index → cost, filled by the optimal search, `is_optimal`)."""
    times, expanded, lengths, ratios, solved = [], [], [], [], 0
    for k, sc in enumerate(scenes):
        try:
            plan = search(steps, sc, max_expansions=100_000)
        except InfeasibleTask:
            continue
        solved += 1
        times.append(plan.seconds * 1e3)
        expanded.append(plan.expansions)
        lengths.append(len(plan.moves))
        if is_optimal:
            optimal[k] = plan.cost
        elif k in optimal:
            ratios.append(plan.cost / optimal[k])
    worst = f"{max(ratios):.3f}" if ratios else "1"
    return (
        f"{solved}/{len(scenes)} | {np.median(lengths):.0f} | {np.median(expanded):.0f} | "
        f"{np.median(times):.1f} | {np.percentile(times, 95):.1f} | {worst}"
    )


def random_scene(rng, near: int, far: int, goal=GOAL, far_rng=None) -> dict:
    obstacles = []
    while len(obstacles) < near:  # in the walking area, clear of the start and the goal
        x, y = rng.uniform(0.15, 1.4), rng.uniform(-0.5, 0.8)
        if math.hypot(x, y) < 0.25 or math.hypot(x - goal[0], y - goal[1]) < 0.2:
            continue
        obstacles.append(
            {
                "x": x,
                "y": y,
                "length": rng.uniform(0.04, 0.12),
                "width": rng.uniform(0.04, 0.12),
                "yaw_deg": rng.uniform(0, 90),
            }
        )
    far_rng = far_rng or np.random.default_rng(99)
    while len(obstacles) < near + far:  # elsewhere in a 20 m × 20 m room (own generator: same near layouts)
        x, y = far_rng.uniform(-10, 10, 2)
        if -0.5 < x < 2.0 and -1.5 < y < 2.0:
            continue
        obstacles.append({"x": x, "y": y, "length": 0.1, "width": 0.1, "yaw_deg": 0.0})
    return {
        "format": "safemotion.scene/1",
        "start": {"support": "right", "x": 0.0, "y": 0.0, "yaw_deg": 0.0},
        "goal": {"x": goal[0], "y": goal[1], "tolerance_m": 0.05},
        "obstacles": obstacles,
        "margin_m": 0.01,
    }


def main() -> None:
    robot = sm.load_robot("hoap3")
    steps = StepSet(robot, Library.load(default_library_path(), robot))
    rng = np.random.default_rng(0)
    a = np.c_[rng.uniform(-1, 1, (10**6, 2)), rng.uniform(-3, 3, 10**6), rng.uniform(0.01, 0.2, (10**6, 2))]
    b = np.c_[rng.uniform(-1, 1, (10**6, 2)), rng.uniform(-3, 3, 10**6), rng.uniform(0.01, 0.2, (10**6, 2))]
    exact = per_pair_ns(C._share_a_point, a, b)
    quick = per_pair_ns(C.overlap_quick, a[:1000], b[:1000])
    grid = per_pair_ns(C.overlap_exact, a[:1000], b[:1000])
    lines = [
        "# Footstep planning (HOAP-3 library, 24 steps; this 2-core machine)",
        "",
        "| test | ns per pair | thesis |",
        "|---|---|---|",
        f"| exact (separating axes), 10⁶ pairs batched | {exact:.0f} | 40,000 |",
        f"| exact, 1000 × 1000 (footprints × obstacles: trigonometry once per rectangle) | {grid:.0f} | "
        "40,000 |",
        f"| quick (world-axis projections), 1000 × 1000 | {quick:.1f} | 500 |",
        "",
    ]
    t = time.perf_counter()
    steps.cost_to_go(0.05)
    table_s = time.perf_counter() - t
    rows = [
        "| obstacles | search | scenes solved | steps (median) | nodes expanded (median) | time median (ms) "
        "| time p95 (ms) | cost / optimal (worst) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for far in (0, 90, 990):
        rng = np.random.default_rng(1)
        scenes = [scene_from_dict(random_scene(rng, 10, far)) for _ in range(15)]
        optimal = {}
        searches = [
            (f"weighted A*, w = {w:g}" if w > 1 else "A* (optimal)", partial(astar, weight=w))
            for w in ((1.0, 1.25, 1.5, 2.0) if far == 0 else (1.0, 1.5))
        ]
        searches.append(("SMHA* (obstacle-aware guide), bound 2", mha_star))  # bound w1·w2 = 2
        for name, search in searches:
            cells = search_row(steps, search, scenes, optimal, name == "A* (optimal)")
            rows.append(f"| {10 + far} | {name} | {cells} |")
            print(rows[-1], flush=True)
    lines += [
        f"Goal {GOAL} m, 10 random obstacles in the walking area (+ others far away), 15 scenes; the "
        f"heuristic's free-space cost-to-go table (5 mm cells, ±1.6 m, 8 postures) built once in "
        f"{table_s:.1f} s (then read from the cache):",
        "",
        *rows,
        "",
    ]
    from safemotion.navigate.follow import follow
    from safemotion.navigate.scene import load_scene

    rows = [
        "| scene | reached | steps | fallbacks | decision median (ms) | p95 (ms) | max (ms) |",
        "|---|---|---|---|---|---|---|",
    ]
    examples = Path(__file__).parents[1] / "examples"
    for name in ("scene_follow", "scene_cluttered"):
        follow(steps, load_scene(examples / f"{name}.json"))  # warm
        run = follow(steps, load_scene(examples / f"{name}.json"))
        d = np.array(run.decisions_s) * 1e3
        rows.append(
            f"| {name} | {run.reached} | {len(run.plan.moves)} | {run.fallbacks} | {np.median(d):.2f} | "
            f"{np.percentile(d, 95):.2f} | {d.max():.2f} |"
        )
        print(rows[-1], flush=True)
    lines += [
        "Following a moving target (`follow`; each decision: read the target, choose, check, and when it "
        "collides the short-horizon weighted A*):",
        "",
        *rows,
        "",
    ]
    rows = ["| depth | nodes expanded | seconds |", "|---|---|---|"]
    sc = scene_from_dict(
        {
            "format": "safemotion.scene/1",
            "start": {"support": "right", "x": 0, "y": 0},
            "goal": {"x": 5.0, "y": 0.0},
            "obstacles": [],
        }
    )
    for depth in range(2, 9):
        t = time.perf_counter()
        try:
            plan = tree_search(steps, sc, depth=depth)
            n = plan.expansions
        except InfeasibleTask as exc:
            n = int(str(exc).split("(")[1].split()[0])
        rows.append(f"| {depth} | {n} | {time.perf_counter() - t:.3f} |")
        print(rows[-1], flush=True)
    lines += ["The thesis's exhaustive tree search (no pruning), unreachable goal, by depth:", "", *rows]
    out = Path(__file__).parent / "results" / "navigate.md"
    out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
