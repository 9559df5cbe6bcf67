"""`safemotion gait`: walk a continuous gait (start, cycles, stop) and show it: speed, energy per metre
against stop-and-go, the walk document, the 3D report, optionally the physics replay."""

from __future__ import annotations

import argparse

from safemotion.cli.options import add_no_report, add_output, int_range, staged_output

MAX_CYCLES = 50


def register(sub) -> None:
    p = sub.add_parser(
        "gait",
        help="walk a continuous gait folder (start, N cycles, stop; every join exact): speed and energy per "
        "metre against stop-and-go, walk_plan.json, report.html (exit 0; 1 it fell, with --simulate)",
    )
    p.add_argument("folder", help="a gait folder (start/swing/transfer/stop.json), e.g. examples/gait_hoap3")
    p.add_argument(
        "--cycles",
        type=int_range(1, MAX_CYCLES),
        default=3,
        help=f"gait cycles (two steps each) between start and stop (1 … {MAX_CYCLES}, default %(default)s)",
    )
    p.add_argument("--simulate", action="store_true", help="replay the walk in MuJoCo as one run first")
    add_output(p, "output folder (walk_plan.json, gait.json, report.html; simulation.json with --simulate)")
    add_no_report(p, "report.html")
    p.set_defaults(func=run)


@staged_output()
def run(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path

    from safemotion.certify.verify import file_robot
    from safemotion.errors import InvalidInput
    from safemotion.report.gait import write_gait_report
    from safemotion.trajectory.motion import Motion

    start = Path(args.folder) / "start.json"
    if not start.is_file():
        raise InvalidInput(f"{args.folder} is not a gait folder: it has no start.json")
    robot = file_robot(Motion.load(start).robot, start)
    lines = write_gait_report(robot, args.folder, args.cycles, args.output, args.simulate, not args.no_report)
    print("\n".join(lines))
    if args.simulate:
        sim = json.loads((Path(args.output) / "simulation.json").read_text())
        return 1 if sim["fell"] else 0
    return 0
