"""The thesis's comparison (docs/SPEC.md §7, Tables 4.1–4.4) on our model: the HOAP-3 step planned with the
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
from _results import write_result

import safemotion as sm
from safemotion.certify.certificate import Certifier
from safemotion.certify.constraints import CONE_KINDS, TASK_KINDS, Safety
from safemotion.errors import SafeMotionError
from safemotion.plan import methods
from safemotion.plan.problem import Problem
from safemotion.tasks.step import step_task

GRIDS = (7, 13, 31, 61, 121, 301, 601)
KIND_LABEL = {
    "dq": "q̇",
    "tau": "Γ",
    "zmp": "ZMP",
    "friction": "friction",
    "fz": "F_z",
    "collision": "collision",
    "ground": "ground",
    "q": "q",
    "cone": "cone",
}


def row(label: str, result) -> str:
    cert = result.certificate
    proven = cert.violations(proven=True)
    worst = cert.worst_violation_by_kind()
    worst_text = ", ".join(f"{KIND_LABEL[k]} {v:.3g} %" for k, v in worst.items()) or "—"
    s = result.seconds
    cpu = f"{s['total']:.1f} s ({s['solver']:.1f} + {s['evaluations']:.1f} + {s['certification']:.1f})"
    return (
        f"| {label} | {result.n_constraints} | {result.iterations} | {len(result.rounds)} | "
        f"{result.cost:.6g} | {result.motion.duration:.4f} | {cpu} | {len(proven)} | {worst_text} | "
        f"{cert.status} |"
    )  # open end


def run(cost: str, quick: bool) -> str:
    """The thesis's table (its contact rows, no headroom), each motion re-certified under the contact wrench
    cone, and the same method planned under the cone with the default safety margins."""
    robot = sm.load_robot("hoap3")
    thesis = Problem.build(robot, step_task(robot, cost=cost, contact="thesis", safety=Safety()))
    cone = Problem.build(robot, step_task(robot, cost=cost))
    cone_check = Certifier.build(robot, "right", 5, CONE_KINDS + TASK_KINDS)
    unit = "s" if cost == "duration" else "J"
    lines = [
        f"HOAP-3 step (left foot −5 → +5 cm, right support), cost = {cost} ({unit}); this machine, 2 cores.",
        "CPU = wall total (IPOPT + our evaluations + interval verification). Violations: limits proven "
        "exceeded by interval analysis, worst per kind in % of the constraint's range. Left: the thesis's "
        "contact rows (ZMP + F_x²+F_y² ≤ μ²F_z²), no headroom; *under the cone*: that motion certified "
        "against the contact wrench cone (no headroom); right: the same method planned under the cone "
        f"with {cone.task.safety.tau:.0%} torque headroom and a {cone.task.safety.cop_m * 1000:.0f} mm CoP "
        "inset (the default).",
        "",
        f"| method | constraints | iterations | rounds | cost ({unit}) | T (s) | CPU | limits violated | "
        "worst violations | certificate | under the cone | cone: cost | cone: CPU | cone: violated | "
        "cone: certificate |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    grids = GRIDS[:4] if quick else GRIDS
    plans = [(f"grid N={n}", lambda p, n=n: methods.grid(p, n)) for n in grids]
    plans += [
        ("guaranteed K=48", methods.guaranteed),
        ("hybrid N=61", methods.hybrid),
        ("exchange N=13", methods.exchange),
    ]
    for label, plan in plans:
        cells = []
        for problem in (thesis, cone):
            start = time.perf_counter()
            try:
                result = plan(problem)
                cells.append((result, None))
            except SafeMotionError as exc:
                last = ""
                if getattr(exc, "x", None) is not None:  # diagnosis only: where the solver stopped
                    c = problem.certifier.certify(problem.motion(exc.x))
                    last = f"last iterate: cost {problem.cost(exc.x, False)[0]:.6g}, {c.status}"
                cells.append((None, f"**failed** after {time.perf_counter() - start:.1f} s: {exc}; {last}"))
        (r0, e0), (r1, e1) = cells
        left = row(label, r0) if r0 else f"| {label} | | | | | | | | {e0} | failed"
        under = cone_check.certify(r0.motion).status if r0 else ""
        if r1:
            s1 = r1.seconds
            right = (
                f"{r1.cost:.6g} | {s1['total']:.1f} s | {len(r1.certificate.violations(proven=True))} | "
                f"{r1.certificate.status}"
            )
        else:
            right = f"| | | {e1}"
        lines.append(f"{left} {under} | {right} |".replace("| |  ", "| | "))
        print(lines[-1], flush=True)
    return "\n".join(lines)


def main(argv: list[str]) -> None:
    which = argv[0] if argv and not argv[0].startswith("-") else "both"
    quick = "--quick" in argv
    for cost in ("duration", "energy") if which == "both" else (which,):
        table = run(cost, quick)
        if not quick:
            write_result(f"plan_{cost}", table)
        print(table)


if __name__ == "__main__":
    np.set_printoptions(precision=4)
    main(sys.argv[1:])
