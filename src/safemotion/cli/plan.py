"""`safemotion plan step|kick`: plan a certified motion and write its report."""

from __future__ import annotations

import argparse

from safemotion.cli.options import (
    add_coefficients,
    add_contact,
    add_duration,
    add_kick_position,
    add_no_report,
    add_output,
    add_robot,
    add_safety,
    finite_float,
    int_range,
    kick_lines,
    kick_position,
    staged_output,
)


def register(sub) -> None:
    from safemotion.certify.constraints import MAX_INTERVALS
    from safemotion.plan.margins import DEFAULT_MARGIN
    from safemotion.plan.methods import METHODS
    from safemotion.plan.request import DEFAULT_INTERVALS

    p = sub.add_parser("plan", help="plan a certified motion and write its report (exit 0 certified, 1 not)")
    p.add_argument("task", choices=["step", "kick"], help="the task to plan")
    add_robot(p)
    p.add_argument(
        "--method",
        choices=sorted(METHODS, key=lambda m: m != "exchange"),
        default="exchange",
        help="exchange (default, ours), hybrid (thesis), grid (uncertified instants, then verified), "
        "guaranteed (thesis: interval suprema over K intervals at every evaluation; 1–3 min)",
    )
    p.add_argument(
        "--cost",
        choices=["duration", "energy"],
        default=None,
        help="default: duration for the step, energy for the kick",
    )
    p.add_argument(
        "--grid",
        type=int_range(2, 1000),
        default=None,
        help="grid size N, 2 … 1000 (default: 31 grid, 61 hybrid, 13 exchange)",
    )
    p.add_argument(
        "--intervals",
        type=int_range(1, MAX_INTERVALS),
        default=DEFAULT_INTERVALS,
        help=f"intervals K of the guaranteed method, 1 … {MAX_INTERVALS} (default %(default)s; K = 6 "
        "stalls on the HOAP-3 step)",
    )
    p.add_argument(
        "--margin",
        type=finite_float(0.0, 0.5),
        default=DEFAULT_MARGIN,
        help="plan this fraction of each range inside its limit, 0 … 0.5 (default %(default)g)",
    )
    p.add_argument(
        "--warm",
        default=None,
        metavar="MOTION.json",
        help="exchange: start from this motion planned before (for this or a nearby task) and the "
        "constraint-instants and multipliers of its plan (measured: the same step 0.11 s, a step 1 cm "
        "longer 0.61 s, cold 0.95 s)",
    )
    add_contact(p)
    add_safety(p)
    p.add_argument(
        "--uncertain",
        default=None,
        help="plan a motion certified for every robot in e.g. 'mass=2%%,com=2mm,mu=0.45..0.55' "
        "(exchange method with room for it)",
    )
    add_task_options(p)
    add_output(p)
    add_no_report(p)
    p.set_defaults(func=run)


def add_task_options(p) -> None:
    """The task's own: support, step length and clearance, Ns, T, the kick's ball."""
    from safemotion.tasks.step import CLEARANCE, STEP_LENGTH

    p.add_argument("--support", choices=["right", "left"], default="right")
    p.add_argument(
        "--length-cm",
        type=finite_float(0.0, 50.0),
        default=None,
        help=f"swing foot from −L to +L (cm, 0 … 50; default {STEP_LENGTH * 100:g} on HOAP-3, scaled by the "
        "robot's leg length)",
    )
    p.add_argument(
        "--clearance-cm",
        type=finite_float(0.0, 50.0),
        default=None,
        help=f"sole corners above the floor at mid-step (cm, 0 … 50; default {CLEARANCE * 100:g} on HOAP-3, "
        "scaled by the robot's leg length)",
    )
    add_coefficients(p)
    add_duration(p)
    add_kick_position(p, prefix="kick: ")


def request_of(args: argparse.Namespace):
    """The `PlanRequest` of a `plan` or `kick plan` command line."""
    from safemotion.certify.constraints import Safety
    from safemotion.plan.request import PlanRequest

    fields = dict(
        task=args.task,
        method=args.method,
        cost=args.cost,
        contact=args.contact,
        safety=Safety.parse(args.safety),
        support=args.support,
        n_coefficients=args.coefficients,
        duration_s=args.duration_s,
        x_m=None if args.x_cm is None else args.x_cm / 100,  # None: the robot's (`tasks.kick.kick_scale`)
        h_m=None if args.h_cm is None else args.h_cm / 100,
    )
    if args.command == "plan":  # `kick plan` has none of these: the request's defaults
        fields.update(
            grid=args.grid,
            intervals=args.intervals,
            margin=args.margin,
            warm=args.warm,
            uncertain=args.uncertain,
            length_m=None if args.length_cm is None else args.length_cm / 100,
            clearance_m=None if args.clearance_cm is None else args.clearance_cm / 100,
        )
    return PlanRequest(**fields)


def plan_and_report(args: argparse.Namespace) -> int:
    """Plan the request of `args` on its robot, write its report into args.output and print where."""
    from rich.console import Console

    from safemotion.output import final
    from safemotion.plan.request import plan_request
    from safemotion.report.report import summary_lines, write_report
    from safemotion.robot.load import load_robot

    console = Console(stderr=True)
    request = request_of(args)
    robot = load_robot(args.robot)
    if request.task == "kick":
        x, h = kick_position(args, robot)  # the robot's defaults, its ranges checked
        print("\n".join(kick_lines(robot, x, h)))
    with console.status("building the model and compiling it (cached after the first run)") as status:

        def progress(message: str) -> None:
            status.update(message)
            console.log(message)

        result = plan_request(robot, request, progress)
        status.update("writing the report")
        files = write_report(robot, result, args.output, html=not args.no_report)
    print("\n".join(summary_lines(result)))
    for key, path in files.items():
        print(f"{key:<13} {final(path)}")
    return 0 if result.certified else 1


@staged_output()
def run(args: argparse.Namespace) -> int:
    return plan_and_report(args)
