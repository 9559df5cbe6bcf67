"""`safemotion …` commands: thin over the library (argparse; heavy imports inside each command)."""

from __future__ import annotations

import argparse
import math
import sys

from safemotion.errors import SafeMotionError


def _robot_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("robot", nargs="?", default="hoap3", help="bundled robot name or URDF path (default hoap3)")


def cmd_model(args) -> int:
    import numpy as np

    from safemotion.model.evaluate import Evaluator
    from safemotion.robot.load import load_robot

    robot = load_robot(args.robot)
    ev = Evaluator.build(robot, "right", native=False)
    z = np.zeros((1, 12))
    com = ev.pointwise(z, z, z)["com"][0]
    print(f"robot        {robot.name}  ({robot.urdf_path})")
    print(f"mass         {robot.mass:.4f} kg")
    print(f"CoM at rest  ({com[0]:+.4f}, {com[1]:+.4f}, {com[2]:+.4f}) m in the right sole frame")
    print(f"friction mu  {robot.mu}")
    print(f"{'joint':<16}{'q_min°':>9}{'q_max°':>9}{'dq_max rad/s':>14}{'tau_max N·m':>13}")
    for j in robot.leg_joints:
        lim = robot.limits[j]
        print(f"{j:<16}{math.degrees(lim['q_min']):>9.1f}{math.degrees(lim['q_max']):>9.1f}"
              f"{lim['dq_max']:>14.2f}{lim['tau_max']:>13.2f}")
    for foot, sole in robot.soles.items():
        (x0, x1), (y0, y1) = sole["x"], sole["y"]
        print(f"sole {foot:<6}  frame {sole['frame']}: x [{x0:+.4f}, {x1:+.4f}] m, y [{y0:+.4f}, {y1:+.4f}] m")
    if robot.fixed_joints:
        fixed = ", ".join(f"{k}={math.degrees(v):.1f}°" for k, v in robot.fixed_joints.items())
        print(f"held fixed   {fixed}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="safemotion", description="Humanoid motions proven safe at every instant.")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("model", help="print the robot model summary")
    _robot_args(p)
    p.set_defaults(func=cmd_model)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except SafeMotionError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
