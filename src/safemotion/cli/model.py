"""`safemotion model`: the robot model's summary."""

from __future__ import annotations

import argparse


def register(sub) -> None:
    from safemotion.robot.registry import DEFAULT as DEFAULT_ROBOT

    p = sub.add_parser("model", help="print the robot model summary")
    p.add_argument(
        "robot",
        nargs="?",
        default=DEFAULT_ROBOT,
        help="bundled robot name, robot description file (ROBOT.json) or URDF path (default %(default)s)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from safemotion.model.summary import summary_lines
    from safemotion.robot.load import load_robot

    print("\n".join(summary_lines(load_robot(args.robot))))
    return 0
