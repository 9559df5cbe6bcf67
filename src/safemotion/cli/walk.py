"""`safemotion walk` and `follow`: footsteps among obstacles with the step library, to a goal or after a
moving target."""

from __future__ import annotations

import argparse
import sys

from safemotion.cli.options import (
    add_library,
    add_no_report,
    add_output,
    add_safety,
    finite_float,
    int_range,
    library_of,
    staged_output,
)

REFUSE_WEAKER = "refuse a library built with less headroom than this"


def register(sub) -> None:
    register_walk(sub)
    register_follow(sub)


def register_walk(sub) -> None:
    from safemotion.navigate.follow import DEFAULT_MAX_STEPS, MAX_STEPS
    from safemotion.navigate.footsteps import (
        DEFAULT_EXPANSIONS,
        DEFAULT_TREE_DEPTH,
        MAX_EXPANSIONS,
        MAX_TREE_DEPTH,
    )
    from safemotion.navigate.planners import MHA_BOUND, WALK_METHODS

    p = sub.add_parser(
        "walk", help="plan footsteps among obstacles with the step library (exit 0 planned, 3 refused)"
    )
    p.add_argument("scene", help="scene JSON (format safemotion.scene/1)")
    add_output(p, "output folder (footsteps.json, footsteps.png, summary.md)")
    p.add_argument(
        "--method",
        choices=WALK_METHODS,
        default="astar",
        help=f"astar (default: cheapest sequence), mha (obstacle-aware multi-heuristic A*, cost ≤ "
        f"--weight × optimal, default {MHA_BOUND:g}), tree (the thesis's exhaustive tree, --depth) or "
        "directional (the thesis's step-by-step rule, with our short-horizon fallback)",
    )
    p.add_argument(
        "--max-steps",
        type=int_range(1, MAX_STEPS),
        default=DEFAULT_MAX_STEPS,
        help=f"directional: give up after this many steps (1 … {MAX_STEPS}, default %(default)s)",
    )
    p.add_argument(
        "--weight",
        type=finite_float(1.0, 100.0),
        default=1.0,
        help="weighted A*: cost ≤ weight × optimal (1 … 100, default %(default)g)",
    )
    p.add_argument(
        "--depth",
        type=int_range(1, MAX_TREE_DEPTH),
        default=DEFAULT_TREE_DEPTH,
        help=f"tree search depth limit (1 … {MAX_TREE_DEPTH}: exponential, ≈ 2 s at 12; default %(default)s)",
    )
    p.add_argument(
        "--max-expansions",
        type=int_range(1, MAX_EXPANSIONS),
        default=DEFAULT_EXPANSIONS,
        help=f"A* expansion limit (1 … {MAX_EXPANSIONS}, default %(default)s)",
    )
    p.add_argument(
        "--deadline-s",
        type=finite_float(0.0, 86400.0, open_low=True),
        default=None,
        help="A* time limit (s, in (0, 86400]; default none)",
    )
    add_in_the_loop(p)
    add_library(p)
    add_safety(p, REFUSE_WEAKER)
    add_no_report(p)
    p.set_defaults(func=run_walk)


def add_in_the_loop(p) -> None:
    """--in-the-loop: the physics chooses where each next step starts."""
    p.add_argument(
        "--in-the-loop",
        action="store_true",
        help="walk with MuJoCo physics in the loop: each next step chosen from where the simulated robot "
        "actually stands (writes simulation.json too)",
    )


def register_follow(sub) -> None:
    from safemotion.navigate.follow import DEFAULT_MAX_STEPS, MAX_STEPS

    p = sub.add_parser(
        "follow", help="follow a (moving) target step by step, directional rule (exit 0 reached, 3 not)"
    )
    p.add_argument("scene", help="scene JSON (format safemotion.scene/1) with a 'target' path or a 'goal'")
    add_output(p, "output folder (footsteps.json, walk.json, footsteps.png, summary.md)")
    p.add_argument(
        "--plain",
        action="store_true",
        help="the thesis's rule alone: no short-horizon search when a chosen step would collide",
    )
    p.add_argument(
        "--max-steps",
        type=int_range(1, MAX_STEPS),
        default=DEFAULT_MAX_STEPS,
        help=f"give up after this many steps (1 … {MAX_STEPS}, default %(default)s)",
    )
    add_in_the_loop(p)
    add_library(p)
    add_safety(p, REFUSE_WEAKER)
    add_no_report(p)
    p.set_defaults(func=run_follow)


def _walking(args: argparse.Namespace):
    from safemotion.certify.constraints import Safety
    from safemotion.navigate.planners import walking

    w = walking(args.scene, library_of(args), Safety.parse(args.safety))
    for line in w.demoted:
        print(f"warning: {line}: not used", file=sys.stderr)
    return w


def _write(args: argparse.Namespace, w, plan, extra: dict | None = None) -> int:
    from safemotion.report.walk import write_footstep_plan

    lines = write_footstep_plan(
        w.robot, w.steps, w.scene, plan, args.output, args.scene, extra, html=not args.no_report
    )
    print("\n".join(lines))
    return 0


def _replayed(args: argparse.Namespace) -> int:
    """Replay the walk just written in one MuJoCo run (the same physics as the loop's) and write it."""
    from pathlib import Path

    from safemotion.output import final
    from safemotion.report.simulation import write_replay
    from safemotion.simulate.files import replay_files

    replayed = replay_files([Path(args.output) / "walk.json"])
    path, plot = write_replay(replayed, args.output)
    print("\n".join(replayed.lines()))
    print(f"replay          {final(path)}\nplot            {final(plot)}")
    return 1 if replayed.simulation.fell else 0


def _progress(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


@staged_output()
def run_walk(args: argparse.Namespace) -> int:
    from safemotion.navigate.planners import plan_footsteps

    w = _walking(args)
    options = {
        "weight": args.weight,
        "max_expansions": args.max_expansions,
        "deadline_s": args.deadline_s,
        "depth": args.depth,
    }
    if not args.in_the_loop:
        plan = plan_footsteps(w.steps, w.scene, args.method, max_steps=args.max_steps, **options)
        return _write(args, w, plan)
    from safemotion.simulate.loop import loop_record, walk_in_loop

    lw = walk_in_loop(w.steps, w.scene, None, args.method, args.max_steps, _progress, **options)
    _write(args, w, lw.plan, {"in_the_loop": loop_record(lw.carrier, lw.replans)})
    return _replayed(args)


@staged_output()
def run_follow(args: argparse.Namespace) -> int:
    import numpy as np

    from safemotion.navigate.planners import follow_target

    w = _walking(args)
    carry = None
    if args.in_the_loop:
        from safemotion.simulate.loop import Carrier

        carry = Carrier(w.steps, w.scene)
    run = follow_target(w.steps, w.scene, plain=args.plain, max_steps=args.max_steps, carry=carry)
    d = np.array(run.decisions_s or [0.0]) * 1000
    print(
        f"following  {'target reached' if run.reached else run.reason} after {len(run.plan.moves)} steps "
        f"(the short-horizon search took over {run.fallbacks} times; {run.waits} steps in place while it ran)"
    )
    print(f"decisions  median {np.median(d):.2f} ms, max {d.max():.2f} ms")
    extra = {
        "targets": [[float(v) for v in t] for t in run.targets],
        "fallbacks": run.fallbacks,
        "steps_in_place": run.waits,
        "outcome": run.reason,
        "decision_ms": {"median": float(np.median(d)), "max": float(d.max())},
    }
    if carry is not None:
        from safemotion.simulate.loop import loop_record

        extra["in_the_loop"] = loop_record(carry)
    _write(args, w, run.plan, extra)
    return _replayed(args) if carry is not None else 0
