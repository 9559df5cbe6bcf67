"""`safemotion kick plan|box|replan`: the kick, a box of safe kicks around it, fast re-planning inside."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from safemotion.cli.options import (
    add_coefficients,
    add_contact,
    add_duration,
    add_kick_position,
    add_no_report,
    add_output,
    add_parallel,
    add_robot,
    add_safety,
    kick_lines,
    kick_position,
    staged_output,
)
from safemotion.errors import SafeMotionError
from safemotion.output import final

KICK_METHODS = (
    "exchange",
    "hybrid",
)  # the kick's methods on the command line (grid is not certified; guaranteed
# takes minutes)


def register(sub) -> None:
    kick = sub.add_parser("kick", help="the kick: plan, prove a box of safe motions, re-plan fast inside it")
    ks = kick.add_subparsers(dest="kick_command", required=True)
    register_plan(ks)
    register_box(ks)
    register_replan(ks)


def register_plan(ks) -> None:
    from safemotion.plan.methods import METHODS

    p = ks.add_parser("plan", help="plan the certified kick and write its report (exit 0 certified, 1 not)")
    add_robot(p)
    p.add_argument(
        "--method",
        choices=[m for m in KICK_METHODS if m in METHODS],
        default="exchange",
        help="exchange (default, ours) or hybrid (thesis)",
    )
    p.add_argument("--cost", choices=["duration", "energy"], default="energy")
    p.add_argument("--support", choices=["right", "left"], default="right")
    add_kick_position(p)
    add_duration(p, ", e.g. 1.5 as the atlas's box kicks,")
    add_coefficients(p)
    add_contact(p)
    add_safety(p)
    add_output(p)
    add_no_report(p)
    p.set_defaults(func=run_plan, task="kick")


def register_box(ks) -> None:
    p = ks.add_parser(
        "box", help="plan a box centre and prove its feasible box (or, with --atlas, the atlas)"
    )
    add_robot(p)
    add_kick_position(p)
    p.add_argument(
        "--atlas",
        action="store_true",
        help="build the robot's default atlas: boxes at its layout's positions, then at the holes of the "
        "coverage map of its rectangle until none is left (replan.kick.atlas_layout; hoap3: 93 boxes, ~6 min "
        "on 2 workers; g1: 28 boxes, ~8 min; resumable: rerun to finish)",
    )
    add_parallel(p, "--atlas: ")
    p.add_argument(
        "--install",
        action="store_true",
        help="make the result the atlas `kick replan` uses by default for this robot",
    )
    add_output(p)
    p.set_defaults(func=run_box)


def register_replan(ks) -> None:
    p = ks.add_parser(
        "replan",
        help="re-plan the kick for a moved ball inside a proven box (milliseconds); "
        "outside every box, a full certified re-optimisation (seconds)",
    )
    add_kick_position(p, required=True)
    p.add_argument(
        "--atlas", default=None, help="atlas JSON (default: the one shipped in the package for --robot)"
    )
    p.add_argument(
        "--robot",
        default=None,
        help="bundled robot whose shipped atlas to use (default: the --atlas file's robot, else hoap3)",
    )
    p.add_argument(
        "--fast-only",
        action="store_true",
        help="refuse (exit 3) a ball outside every box instead of re-optimising in full",
    )
    p.add_argument(
        "--grow-atlas",
        default=None,
        metavar="ATLAS.json",
        help="after a full re-plan, prove a box around this ball position (~20 s) and add it to this "
        "user atlas (created from the --atlas one if missing): the next request nearby is fast",
    )
    add_output(p)
    add_no_report(p, "replan.png, report.html and motion.gif: motion.json alone, the fast path")
    p.set_defaults(func=run_replan)


@staged_output()
def run_plan(args: argparse.Namespace) -> int:
    from safemotion.cli.plan import plan_and_report

    return plan_and_report(args)


def _atlas_progress(args: argparse.Namespace, robot, out: Path):
    """The covering atlas (`library.atlas.build_covering_atlas`) built with a progress bar."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    from safemotion.library.atlas import build_covering_atlas

    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total}"),
        TextColumn("failed {task.fields[failed]}"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
    )
    with Progress(*columns, transient=False) as bar:
        task = bar.add_task("proving boxes", total=1, failed=0)

        def progress(e):
            bar.update(
                task,
                completed=e["done"],
                total=e["total"],
                failed=e["failed"],
                description=f"{e['job']}: {e['status']} ({e['seconds']:.0f} s)",
            )

        def on_round(r, cover):
            s = cover.summary()
            bar.console.print(
                f"round {r}: {s['covered_cells']}/{s['cells']} cells covered"
                + ("" if s["complete"] else "; boxes added at the holes")
            )

        atlas, failed = build_covering_atlas(
            robot, out, workers=args.workers, scheduler=args.scheduler, progress=progress, on_round=on_round
        )
    for f in failed:
        print(f"failed         x = {f['x_m'] * 100:.2f} cm, h = {f['h_m'] * 100:.2f} cm: {f['reason']}")
    return atlas


@staged_output(resumable=lambda args: args.atlas)
def run_box(args: argparse.Namespace) -> int:
    import shutil

    from safemotion.library.atlas import one_box_atlas
    from safemotion.replan.kick import Replanner
    from safemotion.report.kick import write_atlas_files, write_box_page
    from safemotion.robot.load import load_robot

    robot = load_robot(args.robot)  # the kick: the thesis's, scaled to the robot (`tasks.kick.kick_scale`)
    x, h = kick_position(args, robot)
    install = _install_path(robot) if args.install else None  # a robot without one: refused before the work
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    if args.atlas:
        atlas = _atlas_progress(args, robot, out)
    else:
        print("\n".join(kick_lines(robot, x, h)))
        atlas, problem, result, before, after = one_box_atlas(
            robot, x, h, progress=lambda m: print(m, flush=True)
        )
        write_box_page(robot, problem, result, before, after, round(x * 100, 6), round(h * 100, 6), out)
    path, cov = write_atlas_files(Replanner(robot, atlas), out)
    reach = "no hole" if cov["complete"] else "HOLES left" if args.atlas else "one box: its reach"
    print(f"atlas          {final(path)} ({len(atlas.entries)} boxes)")
    print(
        f"coverage       {cov['covered_cells']}/{cov['cells']} cells of x ∈ "
        f"[{cov['x_range_m'][0] * 100:.2f}, {cov['x_range_m'][1] * 100:.2f}] cm, h ∈ "
        f"[{cov['h_range_m'][0] * 100:.2f}, "
        f"{cov['h_range_m'][1] * 100:.2f}] cm proven re-plannable ({reach}; worst bound "
        f"{(cov['worst_bound_m'] or 0) * 1e6:.1f} µm ≤ {cov['tolerance_m'] * 1e6:.0f} µm)"
    )
    print(f"reachable set  {final(out / 'reachable.png')}")
    if install is not None:
        shutil.copyfile(path, install)
        print(f"installed as   {install}")
    return 0


def _install_path(robot) -> Path:
    """Where `--install` puts the robot's atlas: the file its registry entry names (`robot.registry`)."""
    spec = robot.spec
    if spec is None or spec.atlas_file is None:
        raise SafeMotionError(
            f"{robot.name!r} has no shipped kick atlas file to install over; use the built atlas with "
            "`kick replan --atlas FOLDER/kick_atlas.json`"
        )
    return spec.kick_atlas


@staged_output()
def run_replan(args: argparse.Namespace) -> int:
    from safemotion.replan.fast import fast_replan
    from safemotion.replan.kick import Atlas, OutsideBoxes, Replanner, default_atlas_path
    from safemotion.robot.load import load_robot

    atlas = Atlas.load(args.atlas or default_atlas_path(args.robot))
    if args.robot is not None and args.robot != atlas.robot:
        raise SafeMotionError(f"{args.atlas} is an atlas for {atlas.robot!r}, not --robot {args.robot!r}")
    replanner = Replanner(load_robot(atlas.robot), atlas)
    x, h = kick_position(args, replanner.robot)
    try:
        fast = fast_replan(replanner, x, h)
    except OutsideBoxes as exc:
        if args.fast_only:
            raise
        return _full_replan(args, replanner, x, h, exc)
    if args.no_report:  # the fast path: the motion alone, no plotting library loaded
        Path(args.output).mkdir(parents=True, exist_ok=True)
        files = {"motion": fast.motion.save(Path(args.output) / "motion.json")}
    else:
        from safemotion.report.kick import write_fast_replan

        files = write_fast_replan(replanner, fast, Path(args.output))
    print("\n".join(fast.lines(replanner)))
    print(f"motion         {final(files['motion'])}")
    if "plot" in files:
        print(f"plot           {final(files['plot'])}")
    if "report" in files:
        print(f"report         {final(files['report'])}")
    return fast.exit_code


def _grow_atlas(path: Path, replanner, x: float, h: float) -> None:
    """Prove a box around (x, h) and add it to the user atlas at `path` (made from the replanner's if new)."""
    from safemotion.replan.kick import Atlas, AtlasEntry, box_kick

    robot = replanner.robot
    atlas = Atlas.load(path) if path.exists() else replanner.atlas
    if (atlas.support, atlas.duration) != (replanner.atlas.support, replanner.atlas.duration):
        raise SafeMotionError(
            f"{path} holds boxes for another kick (support {atlas.support}, T = {atlas.duration} s)"
        )
    start = time.perf_counter()
    _, result, before, after = box_kick(robot, x, h, atlas.support, atlas.duration)
    atlas = Atlas(
        atlas.robot,
        atlas.support,
        atlas.duration,
        atlas.speed,
        atlas.entries
        + [
            AtlasEntry(x, h, result.cost, after, before).sealed(
                robot, atlas.support, atlas.duration, atlas.speed
            )
        ],
        atlas.coverage,
    )
    atlas.save(path)
    print(
        f"atlas grown    {path}: box at x = {x * 100:.2f} cm, h = {h * 100:.2f} cm proven in "
        f"{time.perf_counter() - start:.1f} s ({len(atlas.entries)} boxes); `kick replan --atlas {path}` "
        "uses it"
    )


def _full_replan(args: argparse.Namespace, replanner, x: float, h: float, why) -> int:
    """Outside every box: a full certified re-optimisation warm-started from the nearest box centre."""
    from safemotion.report.report import summary_lines, write_report

    print(f"fast re-plan   {why}")
    start = time.perf_counter()
    result, entry = replanner.full_plan(x, h)
    seconds = time.perf_counter() - start
    files = write_report(replanner.robot, result, args.output, html=not args.no_report)
    if args.grow_atlas:
        _grow_atlas(Path(args.grow_atlas), replanner, x, h)
    print(
        f"full re-plan   {seconds:.1f} s (exchange, warm start from the box at x = {entry.x_m * 100:.2f} cm, "
        f"h = {entry.h_m * 100:.2f} cm)"
    )
    print("\n".join(summary_lines(result)))
    for key, path in files.items():
        print(f"{key:<13} {final(path)}")
    return 0 if result.certified else 1
