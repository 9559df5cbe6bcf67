"""The thesis's comparison (SPEC §7, Tables 4.1–4.4) on our model: the HOAP-3 step planned with the
continuous constraints on grids of N instants, and by the guaranteed, hybrid and exchange methods.

Run: python benchmarks/bench_plan.py [duration|energy|both] [--quick]
Prints Markdown tables and writes benchmarks/results/plan_<cost>.md. Violations are proven by
interval analysis over the N − 1 grid intervals (a rigorous point value above the limit), never sampled.
Every method starts from the task's first guess; grids finer than 13 instants (and the guaranteed
method) start from the 13-instant optimum, and that preliminary solve is counted in their figures.
"""

from __future__ import annotations

import sys
import time

import numpy as np

import safemotion as sm
from _results import write_result
from safemotion.errors import SafeMotionError
from safemotion.plan import methods
from safemotion.plan.problem import Problem
from safemotion.tasks.step import step_task

GRIDS = (7, 13, 31, 61, 121, 301, 601)
KIND_LABEL = {"dq": "q̇", "tau": "Γ", "zmp": "ZMP", "friction": "friction", "fz": "F_z", "collision": "collision",
              "ground": "ground", "q": "q"}


def row(label: str, result) -> str:
    cert = result.certificate
    proven = cert.violations(proven=True)
    worst = cert.worst_violation_by_kind()
    worst_text = ", ".join(f"{KIND_LABEL[k]} {v:.3g} %" for k, v in worst.items()) or "—"
    s = result.seconds
    cpu = f"{s['total']:.1f} s ({s['solver']:.1f} + {s['evaluations']:.1f} + {s['certification']:.1f})"
    return (f"| {label} | {result.n_constraints} | {result.iterations} | {len(result.rounds)} | {result.cost:.6g} | "
            f"{result.motion.duration:.4f} | {cpu} | {len(proven)} | {worst_text} | {cert.status} |")


def run(cost: str, quick: bool) -> str:
    robot = sm.load_robot("hoap3")
    problem = Problem.build(robot, step_task(robot, cost=cost))
    unit = "s" if cost == "duration" else "J"
    lines = [f"HOAP-3 step (left foot −5 → +5 cm, right support), cost = {cost} ({unit}); this machine, 2 cores.",
             "CPU = wall total (IPOPT + our evaluations + interval verification). Violations: limits proven "
             "exceeded by interval analysis, worst per kind in % of the constraint's range.", "",
             f"| method | constraints | iterations | rounds | cost ({unit}) | T (s) | CPU | limits violated | "
             "worst violations | certificate |", "|---|---|---|---|---|---|---|---|---|---|"]
    plans = [(f"grid N={n}", lambda n=n: methods.grid(problem, n)) for n in (GRIDS[:4] if quick else GRIDS)]
    plans += [("guaranteed K=48", lambda: methods.guaranteed(problem)),
              ("hybrid N=61", lambda: methods.hybrid(problem)),
              ("exchange N=13", lambda: methods.exchange(problem))]
    for label, plan in plans:
        start = time.perf_counter()
        try:
            lines.append(row(label, plan()))
        except SafeMotionError as exc:
            last = ""
            if getattr(exc, "x", None) is not None:  # diagnosis only: where the solver stopped
                cert = problem.certifier.certify(problem.motion(exc.x))
                last = f"last iterate: cost {problem.cost(exc.x, False)[0]:.6g}, {cert.status}"
            lines.append(f"| {label} | | {getattr(exc, 'iterations', '') or ''} | | | | "
                         f"{time.perf_counter() - start:.1f} s | | **failed**: {exc}; {last} | failed |")
        print(lines[-1], flush=True)
    return "\n".join(lines)


def main(argv: list[str]) -> None:
    which = argv[0] if argv and not argv[0].startswith("-") else "both"
    quick = "--quick" in argv
    for cost in (("duration", "energy") if which == "both" else (which,)):
        table = run(cost, quick)
        if not quick:
            write_result(f"plan_{cost}", table)
        print(table)


if __name__ == "__main__":
    np.set_printoptions(precision=4)
    main(sys.argv[1:])
