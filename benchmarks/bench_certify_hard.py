"""Certification on the motions users meet (issue: the hard case): the optimal minimum-time demo step (its
constraints active), the box-centre kick, the energy-optimal step and a violated motion (a 7-instant grid
plan), each under its own task's constraints and safety. Per motion, evaluator (the NumPy walker, the
compiled interpreter, the default) and bound (first order: endpoint mean-value + monotonicity; Taylor: the
default, adding the second-order Taylor form): verdict, boxes, points, time, tightness — the full
certificate (every bound refined to the default tightness) and the fast verdict (`verify`'s default:
refinement stops at the first proven violation).

Run: python benchmarks/bench_certify_hard.py   (Markdown table; benchmarks/results/certify_hard.md). ~2 min
the first time (planning; gcc compiles the interpreter once, ≈ 3 s).
"""

from __future__ import annotations

import os
import time
from dataclasses import replace

import numpy as np
from _results import write_result

import safemotion as sm
from safemotion.certify.certificate import Certifier
from safemotion.certify.constraints import DEFAULT_SAFETY, Safety
from safemotion.model.double_support import model_for
from safemotion.plan.methods import plan
from safemotion.plan.problem import Problem
from safemotion.replan.kick import Atlas, Replanner, default_atlas_path
from safemotion.tasks.step import step_task


def motions(robot):
    step = Problem.build(robot, step_task(robot, cost="duration", contact="cone", safety=DEFAULT_SAFETY))
    yield "optimal min-time step (demo)", plan(step, "exchange").motion
    energy = Problem.build(robot, step_task(robot, cost="energy", contact="cone", safety=DEFAULT_SAFETY))
    yield "energy-optimal step", plan(energy, "exchange").motion
    atlas = Atlas.load(default_atlas_path())
    entry = min(atlas.entries, key=lambda e: abs(e.x_m - 0.01) + abs(e.h_m - 0.03))
    replanner = Replanner(robot, atlas)
    yield (
        "kick (box centre, x = 1 cm, h = 3 cm)",
        replanner.motion(replanner.solve(entry.x_m, entry.h_m), entry.x_m, entry.h_m),
    )
    yield "violated: 7-instant grid plan of the step", plan(step, "grid", n=7).motion


def certify_time(certifier, motion, verdict: bool, repeat: int = 3):
    certifier.certify(motion, verdict=verdict)  # warm
    best, cert = np.inf, None
    for _ in range(repeat):
        t = time.perf_counter()
        cert = certifier.certify(motion, verdict=verdict)
        best = min(best, time.perf_counter() - t)
    return best, cert


def main() -> None:
    robot = sm.load_robot("hoap3")
    rows = [
        "| motion | evaluator | bound | verdict | full: boxes | points | time (ms) | tightness (% of range) "
        "| fast verdict: boxes | time (ms) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, motion in motions(robot):
        motion = motion.for_robot(robot)
        task = motion.task or {}
        kinds, safety = tuple(task["continuous"]), Safety.from_dict(task.get("safety"))
        for evaluator, bound in (("numpy", "Taylor"), ("native", "first order"), ("native", "Taylor")):
            os.environ["SAFEMOTION_INTERVAL"] = evaluator  # read when the certifier builds its tape
            certifier = Certifier.build(
                robot,
                motion.support,
                motion.trajectory.coefficients.shape[1],
                kinds,
                model=model_for(robot, motion.support, 5, task),
                safety=safety,
            )
            if bound == "first order":
                certifier = replace(certifier, curvature_tape=None)
            full_s, full = certify_time(certifier, motion, False)
            fast_s, fast = certify_time(certifier, motion, True)
            assert full.status == fast.status
            # tightness: upper − lower over the constraint's range, worst (max) and median over
            # (row, interval)
            gap = (full.upper - full.lower) / full.scales[:, None] * 100
            rows.append(
                f"| {name} | {evaluator} | {bound} | {full.status} | {full.stats['boxes']} | "
                f"{full.stats['points']} | {full_s * 1e3:.0f} | max {gap.max():.3f}, median "
                f"{np.median(gap):.1e} | "
                f"{fast.stats['boxes']} | {fast_s * 1e3:.0f} |"
            )
            print(rows[-1], flush=True)
    print(write_result("certify_hard", "\n".join(rows)))


if __name__ == "__main__":
    main()
