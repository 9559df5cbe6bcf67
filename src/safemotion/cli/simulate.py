"""`safemotion simulate`: replay motion files (or a walk) in MuJoCo physics."""

from __future__ import annotations

import argparse

from safemotion.cli.options import add_output, finite_float, staged_output


def register(sub) -> None:
    from safemotion.simulate.mjcf import MU_SCALE_RANGE, TIMESTEP_RANGE_S
    from safemotion.simulate.replay import HOAP3_KD, HOAP3_KP, MAX_HOLD_S, MAX_STEPS, Controller

    p = sub.add_parser("simulate", help="replay a motion in MuJoCo physics: exit 0 it stayed up, 1 it fell")
    p.add_argument(
        "motion",
        nargs="+",
        help="motion JSON file(s): several are replayed back to back (a step's "
        "swing then its transfer), or one walk JSON",
    )
    p.add_argument(
        "--kp",
        type=finite_float(0.0, 1e6),
        default=Controller.kp,
        help=f"joint PD stiffness (N·m/rad, 0 … 1e6; default: HOAP-3's {HOAP3_KP:g} × the robot's mass × leg "
        "length ratio to HOAP-3, the value used is in simulation.json)",
    )
    p.add_argument(
        "--kd",
        type=finite_float(0.0, 1e6),
        default=Controller.kd,
        help=f"joint PD damping (N·m·s/rad, 0 … 1e6; default: HOAP-3's {HOAP3_KD:g} × mass × leg^1.5, at "
        "most × the lightest joint inertia's ratio, the value used is in simulation.json)",
    )
    ts_ms = (TIMESTEP_RANGE_S[0] * 1000, TIMESTEP_RANGE_S[1] * 1000)
    p.add_argument(
        "--timestep-ms",
        type=finite_float(*ts_ms),
        default=0.1,
        help=f"physics step (ms, {ts_ms[0]:g} … {ts_ms[1]:g}, default %(default)g; a replay takes at most "
        f"{MAX_STEPS:.0e} steps, ≈ 90 s)",
    )
    p.add_argument(
        "--mu-scale",
        type=finite_float(*MU_SCALE_RANGE),
        default=1.0,
        help=f"floor friction = this × the robot's mu ({MU_SCALE_RANGE[0]:g} … {MU_SCALE_RANGE[1]:g})",
    )
    p.add_argument(
        "--hold-s",
        type=finite_float(0.0, MAX_HOLD_S),
        default=1.0,
        help=f"hold the final posture this long (s, 0 … {MAX_HOLD_S:g}, default %(default)g)",
    )
    p.add_argument("--no-clip", action="store_true", help="do not clip torques at the robot's limits")
    add_output(p, "output folder (simulation.json, simulation.png)")
    p.set_defaults(func=run)


@staged_output()
def run(args: argparse.Namespace) -> int:
    from safemotion.output import final
    from safemotion.report.simulation import write_replay
    from safemotion.simulate.files import replay_files
    from safemotion.simulate.mjcf import PhysicsOptions
    from safemotion.simulate.replay import Controller

    replayed = replay_files(
        args.motion,
        Controller(kp=args.kp, kd=args.kd, clip=not args.no_clip),
        PhysicsOptions(timestep_s=args.timestep_ms / 1000, mu_scale=args.mu_scale),
        hold_s=args.hold_s,
        robot_file=getattr(args, "robot", None),
    )
    path, plot = write_replay(replayed, args.output)
    print("\n".join(replayed.lines()))
    print(f"replay          {final(path)}\nplot            {final(plot)}")
    return 1 if replayed.simulation.fell else 0
