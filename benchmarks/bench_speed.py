"""Certified planning speed (the compiled interval interpreter against the NumPy walker), on the cases users
meet: the kick's box proof, the minimum-time step planned by exchange (cold, and warm from the motion
planned before: the same task, and a step 1 cm longer) and by the guaranteed method.

    python benchmarks/bench_speed.py [--walker]
        (≈ 2 min; --walker adds the NumPy walker's rows, ≈ 3 min more)

Each time is the median of 3 runs (the guaranteed method: one), wall clock on this machine, after a warm-up
(compilation cached). Certifying the hard cases alone: benchmarks/bench_certify_hard.py. Writes
benchmarks/results/speed.md.
"""

from __future__ import annotations

import os
import statistics
import sys

from _results import median_time


def rows(evaluator: str) -> list[str]:
    os.environ["SAFEMOTION_INTERVAL"] = evaluator  # read when a tape is built: build everything after this
    import safemotion as sm
    from safemotion.certify.constraints import DEFAULT_SAFETY
    from safemotion.plan.methods import plan
    from safemotion.plan.problem import Problem
    from safemotion.replan.box import feasible_box
    from safemotion.replan.kick import Atlas, default_atlas_path
    from safemotion.tasks.kick import kick_task
    from safemotion.tasks.step import step_task

    robot = sm.load_robot("hoap3")
    out = []
    atlas = Atlas.load(default_atlas_path())
    entry = min(atlas.entries, key=lambda e: abs(e.x_m - 0.01) + abs(e.h_m - 0.03))
    kick = Problem.build(
        robot, kick_task(robot, entry.x_m, entry.h_m, atlas.support, duration=atlas.duration)
    )
    box = entry.box
    feasible_box(kick.certifier, box.centre, box.indices, box.names, do_expand=False)  # warm-up
    s, (proven, _) = median_time(
        lambda: feasible_box(kick.certifier, box.centre, box.indices, box.names, do_expand=False)
    )
    out.append(
        f"| kick box proof (x = 1 cm, h = 3 cm; 7 parameters, 1,152 pieces) | {evaluator} | {s:.2f} s | "
        f"certified {proven.certificate.certified}, median half-width "
        f"{statistics.median(proven.upper_offset):.4f} rad |"
    )
    print(out[-1], flush=True)

    step = Problem.build(robot, step_task(robot, cost="duration", contact="cone", safety=DEFAULT_SAFETY))
    plan(step, "exchange")  # warm-up
    s, cold = median_time(lambda: plan(step, "exchange"))
    out.append(
        f"| exchange, minimum-time step, cold | {evaluator} | {s:.2f} s | {cold.iterations} iterations, "
        f"{len(cold.rounds)} rounds, certified {cold.certified} |"
    )
    print(out[-1], flush=True)
    s, warm = median_time(lambda: plan(step, "exchange", warm=cold.motion))
    out.append(
        f"| exchange, the same step, warm (`--warm`) | {evaluator} | {s:.2f} s | {warm.iterations} "
        f"iterations, {len(warm.rounds)} rounds, certified {warm.certified} |"
    )
    print(out[-1], flush=True)
    longer = Problem.build(
        robot, step_task(robot, cost="duration", contact="cone", safety=DEFAULT_SAFETY, length=0.06)
    )
    s, moved = median_time(lambda: plan(longer, "exchange", warm=cold.motion))
    out.append(
        f"| exchange, a step 1 cm longer, warm from the first | {evaluator} | {s:.2f} s | {moved.iterations} "
        f"iterations, {len(moved.rounds)} rounds, certified {moved.certified} |"
    )
    print(out[-1], flush=True)
    s, guaranteed = median_time(lambda: plan(step, "guaranteed"), repeat=1)
    out.append(
        f"| guaranteed K = 48, minimum-time step | {evaluator} | {s:.1f} s | {guaranteed.iterations} "
        f"iterations, certified {guaranteed.certified}, T = {guaranteed.cost:.6f} s |"
    )
    print(out[-1], flush=True)
    return out


def main() -> None:
    sys.path.insert(0, os.path.dirname(__file__))
    from _results import write_result

    table = ["| case | interval evaluator | time | detail |", "|---|---|---|---|"]
    table += rows("native")
    if "--walker" in sys.argv:
        table += rows("numpy")
    print(write_result("speed", "\n".join(table)))


if __name__ == "__main__":
    main()
