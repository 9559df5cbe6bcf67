"""`safemotion library build|list|show`: the library of certified steps (docs/SPEC.md §6)."""

from __future__ import annotations

import argparse
import sys

from safemotion.cli.options import (
    add_library,
    add_output,
    add_parallel,
    add_robot,
    add_safety,
    library_of,
    staged_output,
)


def register(sub) -> None:
    library = sub.add_parser("library", help="the library of certified steps (thesis §6): build, list, show")
    ls = library.add_subparsers(dest="library_command", required=True)
    p = ls.add_parser("build", help="plan every step of the graph into a library folder (resumable)")
    add_output(p, "library folder (new, empty, or a build to resume)")
    add_robot(p)
    p.add_argument("--steps", default=None, help="comma-separated step names (default: all 24)")
    p.add_argument("--cost", choices=["duration", "energy"], default="duration")
    add_safety(p, "limits kept free")
    add_parallel(p)
    p.set_defaults(func=run_build)
    p = ls.add_parser("list", help="print the library's steps as a Markdown table")
    add_library(p)
    p.set_defaults(func=run_list)
    p = ls.add_parser("show", help="write a step's plots (swing + transfer)")
    p.add_argument("step", help="step name, e.g. R1-L1")
    add_library(p)
    add_output(p)
    p.set_defaults(func=run_show)


def default_library_path():
    """The step library shipped for the default robot (`robot.registry`)."""
    from safemotion.robot import registry

    return registry.default().step_library


def run_build(args: argparse.Namespace) -> int:
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    from safemotion.certify.constraints import Safety
    from safemotion.library.build import build_library
    from safemotion.output import check_output
    from safemotion.robot.load import load_robot

    check_output(args.output)  # resumable: written in place, each motion atomically
    robot = load_robot(args.robot)
    steps = args.steps.split(",") if args.steps else None
    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total}"),
        TextColumn("certified {task.fields[certified]} failed {task.fields[failed]}"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
    )
    with Progress(*columns, transient=False) as bar:
        task = bar.add_task("planning", total=None, certified=0, failed=0)

        def progress(e):
            bar.update(
                task,
                completed=e["done"],
                total=e["total"],
                certified=e["certified"],
                failed=e["failed"],
                description=f"{e['job']}: {e['status']}",
            )

        lib = build_library(
            robot,
            args.output,
            steps,
            cost=args.cost,
            safety=Safety.parse(args.safety),
            workers=args.workers,
            scheduler=args.scheduler,
            progress=progress,
        )
    good = sum(1 for s in lib.steps.values() if s["certified"])
    print(f"library  {lib.folder} ({good}/{len(lib.steps)} steps certified, model {lib.index['model_hash']})")
    for name, entry in lib.steps.items():
        if not entry["certified"]:
            print(f"failed   {name}: {entry.get('reason')}")
    return 0 if good == len(lib.steps) else 1


def run_list(args: argparse.Namespace) -> int:
    from safemotion.library.store import Library

    lib, _ = Library.open(library_of(args))  # its files checked against its robot
    print(
        f"# Step library {lib.folder} — robot {lib.index['robot']}, model {lib.index['model_hash']}, "
        f"contact {lib.index['contact']}, cost {lib.index['cost']}\n"
    )
    print("| step | from | to | support | swing (s) | transfer (s) | total (s) | certified |")
    print("|---|---|---|---|---|---|---|---|")
    for name, e in sorted(lib.steps.items()):
        if e["certified"]:
            print(
                f"| {name} | {e['from']} | {e['to']} | {e['support']} | {e['swing_duration_s']:.4f} | "
                f"{e['transfer_duration_s']:.4f} | {e['duration_s']:.4f} | yes |"
            )
        else:
            print(
                f"| {name} | {e['from']} | {e['to']} | {e['support']} | – | – | – | no: {e.get('reason')} |"
            )
    return 0


@staged_output()
def run_show(args: argparse.Namespace) -> int:
    from pathlib import Path

    from safemotion.library.store import Library
    from safemotion.output import final
    from safemotion.report.library import plot_step

    lib, robot = Library.open(library_of(args))
    entry = lib.step(args.step)
    if not entry.get("certified"):
        print(f"warning: step {args.step} is NOT certified: {entry.get('reason')}", file=sys.stderr)
    for p in plot_step(robot, lib, args.step, Path(args.output)):
        print(f"plot     {final(p)}")
    return 0
