"""Footstep planning speed (SPEC §6.3): rectangle tests per pair (batched), A* on ~30-step plans among 10,
100 and 1,000 obstacles (median, 95th percentile, nodes expanded), the thesis's tree search by depth
(exponential growth). Prints Markdown tables and writes benchmarks/results/navigate.md. ~3 min here."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

import safemotion as sm
from safemotion.cli import default_library_path
from safemotion.errors import InfeasibleTask
from safemotion.library.store import Library
from safemotion.navigate import collision as C
from safemotion.navigate.footsteps import StepSet, astar, tree_search
from safemotion.navigate.scene import scene_from_dict


def per_pair_ns(f, a, b, repeat=5) -> float:
    f(a, b)
    best = math.inf
    for _ in range(repeat):
        t = time.perf_counter()
        f(a, b)
        best = min(best, time.perf_counter() - t)
    return best / (a.shape[0] * (b.shape[0] if f is not C._share_a_point else 1)) * 1e9


def random_scene(rng, near: int, far: int, goal=(1.2, 0.3), far_rng=None) -> dict:
    obstacles = []
    while len(obstacles) < near:  # in the walking area, clear of the start and the goal
        x, y = rng.uniform(0.15, 1.1), rng.uniform(-0.5, 0.8)
        if math.hypot(x, y) < 0.25 or math.hypot(x - goal[0], y - goal[1]) < 0.2:
            continue
        obstacles.append({"x": x, "y": y, "length": rng.uniform(0.04, 0.12), "width": rng.uniform(0.04, 0.12),
                          "yaw_deg": rng.uniform(0, 90)})
    far_rng = far_rng or np.random.default_rng(99)
    while len(obstacles) < near + far:  # elsewhere in a 20 m × 20 m room (own generator: same near layouts)
        x, y = far_rng.uniform(-10, 10, 2)
        if -0.5 < x < 2.0 and -1.5 < y < 2.0:
            continue
        obstacles.append({"x": x, "y": y, "length": 0.1, "width": 0.1, "yaw_deg": 0.0})
    return {"format": "safemotion.scene/1", "start": {"support": "right", "x": 0.0, "y": 0.0, "yaw_deg": 0.0},
            "goal": {"x": goal[0], "y": goal[1], "tolerance_m": 0.05}, "obstacles": obstacles, "margin_m": 0.01}


def main() -> None:
    robot = sm.load_robot("hoap3")
    steps = StepSet(robot, Library.load(default_library_path(), robot))
    rng = np.random.default_rng(0)
    a = np.c_[rng.uniform(-1, 1, (10**6, 2)), rng.uniform(-3, 3, 10**6), rng.uniform(0.01, 0.2, (10**6, 2))]
    b = np.c_[rng.uniform(-1, 1, (10**6, 2)), rng.uniform(-3, 3, 10**6), rng.uniform(0.01, 0.2, (10**6, 2))]
    exact = per_pair_ns(C._share_a_point, a, b)
    quick = per_pair_ns(C.overlap_quick, a[:1000], b[:1000])
    lines = ["# Footstep planning (HOAP-3 library, 24 steps; this 2-core machine)", "",
             "| test | ns per pair | thesis |", "|---|---|---|",
             f"| exact (separating axes), 10⁶ pairs batched | {exact:.0f} | 40,000 |",
             f"| quick (world-axis projections), 1000 × 1000 | {quick:.1f} | 500 |", ""]
    rows = ["| obstacles | scenes solved | steps (median) | nodes expanded (median) | time median (ms) | "
            "time p95 (ms) |", "|---|---|---|---|---|---|"]
    for far in (0, 90, 990):
        times, expanded, lengths, solved, tried = [], [], [], 0, 0
        rng = np.random.default_rng(1)
        while solved < 10 and tried < 40:
            tried += 1
            sc = scene_from_dict(random_scene(rng, 10, far))
            try:
                plan = astar(steps, sc, max_expansions=100_000)
            except InfeasibleTask:
                continue
            solved += 1
            times.append(plan.seconds * 1e3)
            expanded.append(plan.expansions)
            lengths.append(len(plan.moves))
        rows.append(f"| {10 + far} | {solved}/{tried} | {np.median(lengths):.0f} | {np.median(expanded):.0f} | "
                    f"{np.median(times):.0f} | {np.percentile(times, 95):.0f} |")
        print(rows[-1], flush=True)
    lines += ["A* (optimal), goal (1.2, 0.3) m, 10 random obstacles in the walking area (+ others far away):", "",
              *rows, ""]
    rows = ["| depth | nodes expanded | seconds |", "|---|---|---|"]
    sc = scene_from_dict({"format": "safemotion.scene/1", "start": {"support": "right", "x": 0, "y": 0},
                          "goal": {"x": 5.0, "y": 0.0}, "obstacles": []})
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
