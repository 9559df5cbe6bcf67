"""`safemotion report`: report.html of a motion or walk file."""

from __future__ import annotations

import argparse

from safemotion.cli.options import add_output, add_robot_file, staged_output


def register(sub) -> None:
    p = sub.add_parser(
        "report",
        help="write report.html of a motion or walk file: the robot in 3D, plots, the "
        "certificate table, the solver record, the replay (if simulate ran there)",
    )
    p.add_argument(
        "file",
        help="motion JSON (safemotion.motion/1), walk JSON (safemotion.walk/1) or any planner's walk "
        "(safemotion.plan/1: every phase verified, the violations marked in 3D)",
    )
    add_output(p, "output folder (report.html, motion.gif, plots)")
    add_robot_file(p)
    p.set_defaults(func=run)


@staged_output()
def run(args: argparse.Namespace) -> int:
    from safemotion.output import final
    from safemotion.report.report import report_file

    for key, path in report_file(args.file, args.output, args.robot).items():
        print(f"{key:<13} {final(path)}")
    return 0
