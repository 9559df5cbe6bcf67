"""Model speed: all quantities of the symbolic model for HOAP-3 at 1,000 instants; cold start.

Run: python benchmarks/bench_model.py   (prints a Markdown table, writes benchmarks/results/model.md)
"""

from __future__ import annotations

import os
import tempfile
import time

import numpy as np
from _results import write_result


def best_of(f, n=20):
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return min(times), float(np.median(times))


def main() -> str:
    os.environ["SAFEMOTION_CACHE"] = tempfile.mkdtemp()  # cold: nothing compiled yet
    t0 = time.perf_counter()
    import safemotion as sm
    from safemotion.trajectory.bspline import JointTrajectory

    t_import = time.perf_counter() - t0

    robot = sm.load_robot("hoap3")
    rng = np.random.default_rng(0)
    motion = sm.Motion(
        robot="hoap3",
        support="right",
        joints=robot.leg_joints,
        trajectory=JointTrajectory(rng.normal(scale=0.2, size=(12, 5)), 0.8),
    )
    times = np.linspace(0, 0.8, 1000)

    t0 = time.perf_counter()
    ev = sm.Evaluator.build(robot, "right")
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    ev.at_times(motion, times)
    t_first = time.perf_counter() - t0
    native = best_of(lambda: ev.at_times(motion, times), 50)
    vm = sm.Evaluator.build(robot, "right", native=False)
    vm.at_times(motion, times)
    interp = best_of(lambda: vm.at_times(motion, times), 5)
    n_instr = ev.model.trajectory_function(5).n_instructions()

    rows = [
        ("import safemotion", t_import, "—"),
        ("build SX model (right support)", t_build, "—"),
        ("first evaluation (C codegen + gcc -O1, cached on disk after)", t_first, "cold start ≤ 5 s"),
        ("cold start total", t_import + t_build + t_first, "≤ 5 s"),
        ("1,000 instants, compiled, all quantities (best)", native[0], "≤ 5 ms"),
        ("1,000 instants, CasADi VM (best)", interp[0], "—"),
    ]
    lines = ["| HOAP-3 model, this machine | time | target |", "|---|---|---|"]
    lines += [f"| {name} | {t * 1e3:.2f} ms | {target} |" for name, t, target in rows]
    lines.append(f"\nTape of the (X, t) → all-quantities function: {n_instr} SX instructions.")
    table = "\n".join(lines)
    return write_result("model", table)


if __name__ == "__main__":
    print(main())
