"""`safemotion …` commands: thin over the library (argparse; heavy imports inside each command)."""

from __future__ import annotations

import argparse
import functools
import math
import os
import sys

from safemotion.atomic import atomic_path
from safemotion.errors import SafeMotionError
from safemotion.output import check_output, final, staged


EXIT_CODES = """exit codes (every command):
  0    certified / planned / stayed up / done
  1    a violation proven / not certified / fell
  2    usage: a bad command line (argparse)
  3    bad input, an infeasible task, or a write failure (one `error:` line; nothing written)
  4    undecided: no violation proven, not every bound settled (verify, kick replan)
  70   internal error (a bug: please report it; SAFEMOTION_DEBUG=1 shows the traceback)
  130  interrupted (Ctrl-C; nothing written, a build resumes where it stopped)
outputs: -o DIR is written all at once when the command succeeds; files of the same name in DIR are
replaced, others kept."""
DEFAULT_SAFETY_TEXT = "tau=10%,cop=5mm"  # = safemotion.certify.constraints.DEFAULT_SAFETY
INTERNAL_ERROR = 70  # exit code of an unexpected exception (a bug); EX_SOFTWARE of sysexits.h


def finite_float(lo: float, hi: float, open_low: bool = False):
    """argparse type: a finite number in [lo, hi] (or (lo, hi] with `open_low`); NaN, ∞ and others refused."""
    def number(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not (math.isfinite(value) and lo <= value <= hi) or (open_low and value == lo):
            raise argparse.ArgumentTypeError(f"expected a finite number in {'(' if open_low else '['}{lo:g}, {hi:g}], "
                                             f"got {text!r}")
        return value
    return number


def int_range(lo: int, hi: int):
    """argparse type: an integer in [lo, hi]."""
    def integer(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"expected an integer in [{lo}, {hi}], got {text!r}")
        return value
    return integer


def _staged_output(resumable=lambda args: False):
    """Decorator: the command writes into a staging folder moved onto `-o` only when it succeeds
    (`safemotion.output`); a resumable build (`resumable(args)`) writes in place, its -o checked first."""
    def wrap(func):
        @functools.wraps(func)
        def run(args) -> int:
            if resumable(args):
                check_output(args.output)
                return func(args)
            with staged(args.output) as out:
                return func(argparse.Namespace(**{**vars(args), "output": str(out)}))
        return run
    return wrap


def _contact_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--contact", choices=["cone", "thesis"], default="cone",
                   help="contact model: cone (default: the sole's full contact wrench cone) or thesis "
                        "(ZMP in the sole + F_x²+F_y² ≤ μ²F_z², no yaw moment)")
    p.add_argument("--safety", default=DEFAULT_SAFETY_TEXT,
                   help=f"limits kept free for the controller, e.g. 'tau=10%%,cop=5mm' (default "
                        f"{DEFAULT_SAFETY_TEXT.replace('%', '%%')}; 'none' for the bare limits)")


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


def _motion_robot(args, motion_robot, motion_path, fixed_joints):
    """The robot a motion file names (or --robot robot.json), relative paths against the file's folder."""
    from pathlib import Path

    from safemotion.robot.load import robot_from_description
    from safemotion.trajectory.motion import read_json

    if getattr(args, "robot", None):
        return robot_from_description(read_json(args.robot), Path(args.robot).parent, fixed_joints)
    if motion_robot is None:
        raise SafeMotionError("the motion file names no robot: give it a 'robot' field or --robot robot.json")
    return robot_from_description(motion_robot, Path(motion_path).parent, fixed_joints)


def _verify_kinds(args, motion) -> tuple[tuple[str, ...], str | None]:
    """(the kinds to check, why the check is partial or None): by default every kind of the motion's phase
    plus any its task adds (`certify.binding.required_kinds`); `--only` or `--contact thesis` narrow it."""
    from safemotion.certify.binding import required_kinds
    from safemotion.certify.constraints import ALL_KINDS

    full = required_kinds(motion)
    kinds = full
    if args.contact == "thesis":
        kinds = tuple(k for k in full if k != "cone") + ("zmp", "friction")
    if args.only is not None:
        asked = tuple(k.strip() for k in args.only.split(",") if k.strip())
        unknown = sorted(set(asked) - set(ALL_KINDS))
        if not asked or unknown:
            raise SafeMotionError(f"--only {args.only!r}: expected a comma-separated list of {', '.join(ALL_KINDS)}")
        kinds = asked
    missing = [k for k in full if k not in kinds]
    return kinds, (f"only {', '.join(kinds)} checked; not {', '.join(missing)}" if missing else None)


def cmd_verify(args) -> int:
    from safemotion.certify.binding import seal
    from safemotion.certify.certificate import certify, certify_splines
    from safemotion.certify.constraints import Safety
    from safemotion.trajectory.motion import Motion, read_json, read_motion, write_json

    data = read_json(args.motion)
    motion = read_motion(args.motion)
    fixed = getattr(motion, "fixed_joints", None) or data.get("fixed_joints") or None
    robot = _motion_robot(args, motion.robot, args.motion, fixed)
    task = motion.task or {}
    kinds, partial = _verify_kinds(args, motion)
    safety = Safety.parse(args.safety) if args.safety is not None else Safety.from_dict(task.get("safety"))
    sensitivity = None
    if args.uncertain is None and task.get("uncertainty"):  # planned for a family: verify it for that family
        u = task["uncertainty"]
        mu = f",mu={u['mu'][0]}..{u['mu'][1]}" if u.get("mu") else ""
        args.uncertain = f"mass={u['mass']},com={u['com_m']}{mu}"
    if args.uncertain:
        from safemotion.certify.uncertainty import Uncertainty, certify_uncertain
        cert, sensitivity = certify_uncertain(robot, motion, Uncertainty.parse(args.uncertain), kinds,
                                              args.intervals or 48, args.tightness, safety, verdict=not args.full)
    else:
        run = certify if isinstance(motion, Motion) else certify_splines
        cert = run(robot, motion, constraints=kinds, intervals=args.intervals, tightness=args.tightness,
                   safety=safety, verdict=not args.full)
    rows = cert.worst()
    if not args.all:
        rows = sorted(rows, key=lambda r: r["margin_pct"])[: args.top]
    print(f"{'constraint':<24}{'worst margin %':>15}{'upper bound':>14}   where (s)")
    for r in rows:
        lo, hi = r["argmax"]
        print(f"{r['constraint']:<24}{r['margin_pct']:>15.3f}{r['upper']:>14.5g}   [{lo:.5f}, {hi:.5f}]")
    st = cert.stats
    shape = "its own B-spline family" if isinstance(motion, Motion) else (
        f"{st['pieces']} exact spline pieces of degree ≤ {st['degree']}")
    verdict = cert.status.upper()
    if partial and cert.certified:
        verdict = f"PARTIAL — certified for the kinds asked only ({partial})"
    elif partial:
        verdict += f" (partial check: {partial})"
    print(f"\n{len(cert.constraints)} constraints x {cert.upper.shape[1]} intervals ({shape}; kinds "
          f"{', '.join(kinds)}; safety {safety.to_dict()}): {verdict} ({st['boxes']} interval boxes, "
          f"{st['points']} points, {st['seconds']:.3f} s)")
    if cert.violated:
        worst = max(cert.violations(proven=True), key=lambda r: r["lower"] / cert.scales[cert.constraints.index(
            r["constraint"])])
        print(f"proven excess: {worst['constraint']} exceeds its limit by at least {worst['lower']:.5g} "
              f"({worst['lower'] / cert.scales[cert.constraints.index(worst['constraint'])] * 100:.3g} % of range)")
    if sensitivity:
        print(f"uncertainty {cert.stats['uncertainty']}: what hurts most (first order, at the nominal maximum):")
        for r in sensitivity:
            print(f"  {r['constraint']:<22} robust margin {r['robust_margin_pct']:8.3f} %   hurts most: "
                  f"{r['parameter']} ({r['effect_pct']:.3f} % of range; all parameters {r['all_parameters_pct']:.3f} %)")
    if args.write:
        certificate = seal(robot, data, cert)
        data.update(certified=cert.certified and not partial, certificate=certificate)
        write_json(args.motion, data)
        print(f"certificate written into {args.motion} (bound to its content by SHA-256)")
    return {"certified": 0, "violated": 1, "undecided": 4}[cert.status]


@_staged_output()
def cmd_plan(args) -> int:
    from rich.console import Console

    from safemotion.plan.methods import plan
    from safemotion.plan.problem import Problem
    from safemotion.report.report import summary_lines, write_report
    from safemotion.robot.load import load_robot
    from safemotion.tasks.step import step_task

    from safemotion.certify.constraints import Safety

    console = Console(stderr=True)
    robot = load_robot(args.robot)
    safety = Safety.parse(args.safety)
    options = {"margin": args.margin}
    if args.grid is not None:
        if args.method == "guaranteed":
            raise SafeMotionError("--grid does not apply to --method guaranteed (use --intervals)")
        options["n"] = args.grid
    if args.method == "guaranteed":
        options["intervals"] = args.intervals
    if getattr(args, "warm", None) is not None:  # (demo and kick plan have no --warm)
        from safemotion.trajectory.motion import Motion
        if args.method != "exchange" or getattr(args, "uncertain", None):
            raise SafeMotionError("--warm starts the exchange method (--method exchange, without --uncertain)")
        options["warm"] = Motion.load(args.warm)
    with console.status("building the model and compiling it (cached after the first run)") as status:
        if args.task == "kick":
            from safemotion.tasks.kick import kick_task
            task = kick_task(robot, x=args.x_cm / 100, h=args.h_cm / 100, support=args.support,
                             cost=args.cost or "energy", duration=getattr(args, "duration_s", None),
                             contact=args.contact, safety=safety, n_coefficients=args.coefficients)
        else:
            task = step_task(robot, support=args.support, cost=args.cost or "duration", length=args.length_cm / 100,
                             clearance=args.clearance_cm / 100, contact=args.contact, safety=safety,
                             n_coefficients=args.coefficients, duration=args.duration_s)
        problem = Problem.build(robot, task)

        def progress(message: str) -> None:
            status.update(message)
            console.log(message)
        if getattr(args, "uncertain", None):
            from safemotion.certify.uncertainty import Uncertainty
            from safemotion.plan.robust import robust_exchange
            if args.method != "exchange":
                raise SafeMotionError("--uncertain plans with the exchange method (--method exchange)")
            options.pop("intervals", None)
            result = robust_exchange(problem, Uncertainty.parse(args.uncertain), progress=progress, **options)
        else:
            result = plan(problem, args.method, progress=progress, **options)
        status.update("writing the report")
        files = write_report(robot, result, args.output, html=not getattr(args, "no_report", False))
    print("\n".join(summary_lines(result)))
    for key, path in files.items():
        print(f"{key:<13} {final(path)}")
    return 0 if result.certified else 1


def cmd_kick_plan(args) -> int:
    args.task, args.grid, args.margin, args.intervals = "kick", None, 1e-3, None  # no guaranteed here
    return cmd_plan(args)


@_staged_output(resumable=lambda args: args.atlas)
def cmd_kick_box(args) -> int:
    import shutil
    from pathlib import Path

    from safemotion.replan.kick import Atlas, AtlasEntry, Replanner, box_kick, default_atlas_path
    from safemotion.report.kick import box_table, reachable_report
    from safemotion.tasks.kick import IMPACT_SPEED
    from safemotion.report.report import write_report
    from safemotion.robot.load import load_robot
    from safemotion.trajectory.motion import write_json

    robot = load_robot("hoap3")
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    if args.atlas:
        atlas = _build_atlas(robot, out, args)
    else:
        problem, result, before, after = box_kick(robot, args.x_cm / 100, args.h_cm / 100,
                                                  progress=lambda m: print(m, flush=True), expand=True)
        write_report(robot, result, out / "centre")
        atlas = Atlas(robot.name, problem.task.support, problem.task.duration_bounds[0], IMPACT_SPEED,
                      [AtlasEntry(args.x_cm / 100, args.h_cm / 100, result.cost, after, before).sealed(
                          robot, problem.task.support, problem.task.duration_bounds[0], IMPACT_SPEED)])
        text = (f"# Feasible box around the kick x = {args.x_cm} cm, h = {args.h_cm} cm (T = {atlas.duration} s)\n\n"
                f"{box_table(after, before)}\n\nproven in {after.seconds:.1f} s; centre energy {result.cost:.4f} J\n")
        (out / "box.md").write_text(text)
    path = atlas.save(out / "kick_atlas.json")
    reach = reachable_report(Replanner(robot, atlas), out / "reachable.png")
    write_json(out / "reachable.json", reach)
    cov = reach["coverage"]
    print(f"atlas          {final(path)} ({len(atlas.entries)} boxes)")
    print(f"coverage       {cov['covered_cells']}/{cov['cells']} cells of x ∈ [{cov['x_range_m'][0] * 100:.2f}, "
          f"{cov['x_range_m'][1] * 100:.2f}] cm, h ∈ [{cov['h_range_m'][0] * 100:.2f}, {cov['h_range_m'][1] * 100:.2f}] cm "
          f"proven re-plannable ({'no hole' if cov['complete'] else 'HOLES left' if args.atlas else 'one box: its reach'}; worst bound "
          f"{(cov['worst_bound_m'] or 0) * 1e6:.1f} µm ≤ {cov['tolerance_m'] * 1e6:.0f} µm)")
    print(f"reachable set  {final(out / 'reachable.png')}")
    if args.install:
        shutil.copyfile(path, default_atlas_path())
        print(f"installed as   {default_atlas_path()}")
    return 0


def _build_atlas(robot, out, args):
    """The default atlas: boxes at ATLAS_POSITIONS, then at the holes of its coverage map until it has
    none (`library.atlas.build_covering_atlas`), on the library's parallel machinery, with a progress bar."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    from safemotion.library.atlas import build_covering_atlas

    columns = (TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
               TextColumn("failed {task.fields[failed]}"), TimeElapsedColumn(), TimeRemainingColumn())
    with Progress(*columns, transient=False) as bar:
        task = bar.add_task("proving boxes", total=1, failed=0)

        def progress(e):
            bar.update(task, completed=e["done"], total=e["total"], failed=e["failed"],
                       description=f"{e['job']}: {e['status']} ({e['seconds']:.0f} s)")

        def on_round(r, cover):
            s = cover.summary()
            bar.console.print(f"round {r}: {s['covered_cells']}/{s['cells']} cells covered"
                              + ("" if s["complete"] else "; boxes added at the holes"))
        atlas, failed = build_covering_atlas(robot, out, workers=args.workers, scheduler=args.scheduler,
                                             progress=progress, on_round=on_round)
    for f in failed:
        print(f"failed         x = {f['x_m'] * 100:.2f} cm, h = {f['h_m'] * 100:.2f} cm: {f['reason']}")
    return atlas


@_staged_output()
def cmd_kick_replan(args) -> int:
    from pathlib import Path

    from safemotion.model.evaluate import electric_energy
    import time

    from safemotion.replan.kick import Atlas, OutsideBoxes, Replanner, certified, default_atlas_path
    from safemotion.report.kick import plot_replan
    from safemotion.robot.load import load_robot
    from safemotion.trajectory.motion import Motion

    atlas = Atlas.load(args.atlas or default_atlas_path())
    robot = load_robot(atlas.robot)
    replanner = Replanner(robot, atlas)
    x, h = args.x_cm / 100, args.h_cm / 100
    try:
        replanner.solve(x, h)  # first call warms caches; the second is timed
    except OutsideBoxes as exc:
        if args.fast_only:
            raise
        return _kick_full_replan(args, robot, replanner, x, h, exc)
    result = replanner.solve(x, h)
    motion = replanner.motion(result, x, h)
    energy = electric_energy(robot, motion)
    start = time.perf_counter()
    motion, proof = certified(robot, motion.with_(cost={"name": "energy", "value": energy, "unit": "J"}))
    proof_s = time.perf_counter() - start
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    path = motion.save(out / "motion.json")
    box = result.entry.box
    centre = Motion.from_parameters(box.centre, replanner.basis.n_coefficients, robot=robot.name,
                                    support=atlas.support, joints=tuple(robot.leg_joints), task=motion.task)
    plot = plot_replan(robot, box, motion, centre, out / "replan.png")
    report = None
    if not args.no_report:
        from safemotion.report.report import motion_plots, motion_summary, write_views
        plots = {"replan": plot, **motion_plots(robot, motion, box.certificate, out)}
        report = write_views(robot, motion, proof, out, motion_summary(motion, proof) + [
            f"re-planned    in {result.seconds * 1000:.2f} ms inside the proven box of the ball at x = "
            f"{result.entry.x_m * 100:.1f} cm, h = {result.entry.h_m * 100:.1f} cm (its bound proof covers every "
            f"motion in it), then this motion proven again in {proof_s * 1000:.0f} ms (the table)"], plots,
            captions={"replan": "the re-planned kick (foot path, ZMP) inside the envelope of its box's motions"})["report"]
    print(f"solve          {result.seconds * 1000:.2f} ms ({result.iterations} Gauss-Newton iterations, "
          f"box of the ball at x = {result.entry.x_m * 100:.1f} cm, h = {result.entry.h_m * 100:.1f} cm)")
    print(f"impact         contact point {result.position_error_m * 1000:.4f} mm from the target, velocity "
          f"{result.velocity_error_m_s:.4f} m/s from {atlas.speed} m/s forward")
    print(f"energy         {energy:.4f} J (box centre {result.entry.energy_j:.4f} J)")
    print(f"certified      {proof.status.upper()} — the written motion proven again in {proof_s * 1000:.0f} ms "
          f"(its box's bound proof covers every motion in the box; {len(replanner.unbound)} unbound boxes ignored)")
    print(f"motion         {final(path)}")
    print(f"plot           {final(plot)}")
    if report:
        print(f"report         {final(report)}")
    return {"certified": 0, "violated": 1, "undecided": 4}[proof.status]


def _grow_atlas(args, robot, replanner, x: float, h: float) -> None:
    """Prove a box around (x, h) and add it to the user atlas `args.grow_atlas`."""
    import time
    from pathlib import Path

    from safemotion.replan.kick import Atlas, AtlasEntry, box_kick

    path = Path(args.grow_atlas)
    atlas = Atlas.load(path) if path.exists() else replanner.atlas
    if (atlas.support, atlas.duration) != (replanner.atlas.support, replanner.atlas.duration):
        raise SafeMotionError(f"{path} holds boxes for another kick (support {atlas.support}, T = {atlas.duration} s)")
    start = time.perf_counter()
    _, result, before, after = box_kick(robot, x, h, atlas.support, atlas.duration)
    atlas = Atlas(atlas.robot, atlas.support, atlas.duration, atlas.speed,
                  atlas.entries + [AtlasEntry(x, h, result.cost, after, before).sealed(
                      robot, atlas.support, atlas.duration, atlas.speed)], atlas.coverage)
    atlas.save(path)
    print(f"atlas grown    {path}: box at x = {x * 100:.2f} cm, h = {h * 100:.2f} cm proven in "
          f"{time.perf_counter() - start:.1f} s ({len(atlas.entries)} boxes); `kick replan --atlas {path}` uses it")


def _kick_full_replan(args, robot, replanner, x: float, h: float, why) -> int:
    """Outside every box: a full certified re-optimisation warm-started from the nearest box centre."""
    import time

    from safemotion.report.report import summary_lines, write_report
    print(f"fast re-plan   {why}")
    start = time.perf_counter()
    result, entry = replanner.full_plan(x, h)
    seconds = time.perf_counter() - start
    files = write_report(robot, result, args.output, html=not args.no_report)
    if args.grow_atlas:
        _grow_atlas(args, robot, replanner, x, h)
    print(f"full re-plan   {seconds:.1f} s (exchange, warm start from the box at x = {entry.x_m * 100:.2f} cm, "
          f"h = {entry.h_m * 100:.2f} cm)")
    print("\n".join(summary_lines(result)))
    for key, path in files.items():
        print(f"{key:<13} {final(path)}")
    return 0 if result.certified else 1


@_staged_output()
def cmd_demo(args) -> int:
    args.task, args.robot, args.method, args.cost, args.grid, args.margin = "step", "hoap3", "exchange", "duration", None, 1e-3
    args.support, args.length_cm, args.clearance_cm, args.intervals = "right", 5.0, 1.0, None
    args.contact, args.safety, args.coefficients, args.duration_s = "cone", DEFAULT_SAFETY_TEXT, 5, None
    print("safemotion demo: the HOAP-3 step of the thesis (left foot 5 cm behind → 5 cm ahead, right foot "
          "support), minimum time, planned by the exchange method and certified by interval analysis, then "
          "replayed in MuJoCo physics.")
    code = cmd_plan(args)
    if code != 0:
        return code
    from pathlib import Path
    replay = argparse.Namespace(motion=str(Path(args.output) / "motion.json"), output=args.output, kp=100.0, kd=2.0,
                                timestep_ms=0.1, mu_scale=1.0, hold_s=1.0, no_clip=False)
    code = cmd_simulate(replay)
    with open(Path(args.output) / "summary.md", "a") as f:
        f.write("\n## Physics replay (MuJoCo, torques clipped at the limits, then 1 s hold)\n\n"
                "`simulation.json`\n\n![physics replay](simulation.png)\n")
    if not args.no_report:  # again, now with the replay
        files = _report_file(str(Path(args.output) / "motion.json"), args.output, refresh=True)
        print(f"report          {final(files['report'])}  (open it in a browser: the step in 3D, plots, certificate)")
    return code


@_staged_output()
def cmd_simulate(args) -> int:
    from pathlib import Path

    import numpy as np

    from safemotion.report.simulation import plot_simulation
    from safemotion.simulate.mjcf import PhysicsOptions
    from safemotion.simulate.replay import LOADED_SHARE, Controller, Replay
    from safemotion.trajectory.motion import read_json, read_motion, write_json

    from safemotion.navigate.walk import FORMAT as WALK, walk_motions

    files = [args.motion] if isinstance(args.motion, str) else list(args.motion)
    motions, walk = [], None
    for f in files:  # a walk file holds a whole sequence
        data = read_json(f)
        if data.get("format") == WALK:
            if len(files) > 1:
                raise SafeMotionError("a walk file is replayed on its own, not with other motion files")
            walk = data
        motions += walk_motions(data)[0] if data.get("format") == WALK else [read_motion(f)]
    motion = motions[0]
    fixed = getattr(motion, "fixed_joints", None) or read_json(files[0]).get("fixed_joints") or None
    robot = _motion_robot(args, motion.robot, files[0], fixed)
    standing = _replay_standing(robot, files, motions, walk)
    options = PhysicsOptions(timestep_s=args.timestep_ms / 1000, mu_scale=args.mu_scale)
    controller = Controller(kp=args.kp, kd=args.kd, clip=not args.no_clip)
    sim = Replay(robot, options).run(motions if len(motions) > 1 else motion, controller, hold_s=args.hold_s)
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    path = write_json(out / "simulation.json", {"motion": [str(final(f)) for f in files] if len(files) > 1 else
                                                str(final(files[0])),
                                                **sim.to_dict()})
    plot = plot_simulation(robot, motion, sim, out / "simulation.png")
    verdict = "FELL" if sim.fell else "stayed up"
    print(f"physics replay  {verdict} ({sim.duration_s:.3f} s motion + {sim.hold_s:.1f} s hold, MuJoCo, "
          f"{sim.model['timestep_s'] * 1000:.2f} ms steps, torques {'clipped at' if controller.clip else 'not clipped to'} "
          f"the limits; {sim.seconds:.2f} s wall)")
    if len({m.support for m in motions}) == 1:
        print(f"support foot    tilt {sim.support_tilt_max_deg:.3f}°, slip {sim.support_slip_loaded_max_mm:.3f} mm while "
              f"loaded (≥ {LOADED_SHARE:.0%} of the weight; {sim.support_slip_max_mm:.3f} mm at any load), "
              f"yaw {sim.support_yaw_max_deg:.3f}°")
    if len(sim.landings) > 1:
        worst = max(sim.landings, key=lambda x: x["error_mm"])
        print(f"steps           {len(sim.landings)} landings, worst {worst['error_mm']:.2f} mm and "
              f"{max(x['yaw_error_deg'] for x in sim.landings):.3f}° from the plan; soles slipped ≤ "
              f"{sim.loaded_slip_max_mm:.3f} mm and turned ≤ {sim.loaded_yaw_max_deg:.3f}° while loaded")
    if walk is not None:
        from safemotion.navigate.footsteps import compose
        origin = np.asarray(walk["steps"][0]["support_pose"], float)
        goal, tol = walk["footsteps"].get("goal"), walk["footsteps"].get("tolerance_m")
        last = walk["footsteps"]["steps"][-1]
        foot = "left" if last["support"] == "right" else "right"
        end = compose(origin, np.r_[sim.series[f"xy_{foot}"][-1], sim.series[f"yaw_{foot}"][-1]])
        miss = float(np.hypot(*(end[:2] - np.asarray(last["landing_pose"][:2]))))
        line = f"final foot      {foot} sole at ({end[0]:.4f}, {end[1]:.4f}) m, {miss * 1e3:.2f} mm from its plan"
        if goal is not None:
            line += f", {float(np.hypot(*(end[:2] - goal))):.4f} m from the goal (tolerance {tol} m)"
        print(line)
    elif len(motions) > 1:
        print(f"landed foot     {sim.landing_error_mm:.3f} mm and {sim.landing_yaw_error_deg:.3f}° from the plan; then "
              f"slip {sim.placed_slip_loaded_max_mm:.3f} mm while loaded ({sim.placed_slip_max_mm:.3f} mm at any load), "
              f"yaw {sim.placed_yaw_max_deg:.3f}°")
    print(f"tracking        max {sim.tracking_error_max_deg:.3f}°, CoP vs planned ZMP {sim.cop_vs_zmp_rms_mm:.2f} mm RMS, "
          f"peak torque demand {sim.torque_ratio_max:.3f} × limit")
    if sim.impact_error_mm is not None:
        print(f"impact          contact point {sim.impact_error_mm:.2f} mm from the target, "
              f"forward speed {sim.impact_speed_m_s:.3f} m/s")
    print(f"certificate     {standing}")
    print(f"replay          {final(path)}\nplot            {final(plot)}")
    return 1 if sim.fell else 0


def _replay_standing(robot, files, motions, walk) -> str:
    """What the replayed motions' certificates are worth, recomputed (bound to their content or not)."""
    from safemotion.certify.binding import status
    from safemotion.navigate.walk import walk_standing
    from safemotion.trajectory.motion import read_json
    if walk is not None:
        standings = [st for _, _, st in walk_standing(robot, walk)]
    else:
        standings = [status(robot, read_json(f), m) for f, m in zip(files, motions)]
    bad = [st.reason for st in standings if not st.certified]
    if not bad:
        return f"every replayed motion CERTIFIED ({len(standings)}; bound to its content by SHA-256)"
    return f"{len(bad)} of {len(standings)} replayed motions NOT certified ({bad[0]}): the replay is physics only"


def _report_file(path: str, output: str, robot_file: str | None = None, refresh: bool = False) -> dict:
    """report.html (and plots, motion.gif) of a motion or walk file, into `output`."""
    from pathlib import Path

    from safemotion.navigate.walk import FORMAT as WALK
    from safemotion.report.report import report_motion_file, report_walk_file
    from safemotion.trajectory.motion import FORMAT as MOTION, Motion, read_json

    data = read_json(path)
    fmt = data.get("format", MOTION if ("parametrisation" in data or "splines" in data) else None)
    if fmt not in (WALK, MOTION):
        raise SafeMotionError(f"{path!r} is not a motion or walk file: format is {fmt!r}, expected {MOTION!r} or "
                              f"{WALK!r}")
    ns = argparse.Namespace(robot=robot_file)
    try:
        if fmt == WALK:
            from safemotion.navigate.walk import walk_motions
            first = walk_motions(data)[0][0]
            robot = _motion_robot(ns, first.robot, path, None)
            return report_walk_file(robot, data, output, Path(path).parent)
        if "parametrisation" not in data:
            raise SafeMotionError(f"{path!r} holds portable splines only: `verify` certifies it, the report needs "
                                  "a safemotion motion file (with 'parametrisation')")
        motion = Motion.from_dict(data)
    except (KeyError, TypeError, IndexError) as exc:
        raise SafeMotionError(f"{path!r} is not a valid {fmt} file: missing or malformed field {exc}") from exc
    robot = _motion_robot(ns, motion.robot, path, data.get("fixed_joints") or None)
    return report_motion_file(robot, motion.for_robot(robot), data, output, Path(path).parent, refresh)


@_staged_output()
def cmd_report(args) -> int:
    files = _report_file(args.file, args.output, args.robot)
    for key, path in files.items():
        print(f"{key:<13} {final(path)}")
    return 0


def default_library_path():
    from importlib.resources import files
    return files("safemotion") / "data" / "step_library_hoap3"


def cmd_library_build(args) -> int:
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    from safemotion.certify.constraints import Safety
    from safemotion.library.build import build_library
    from safemotion.robot.load import load_robot

    check_output(args.output)  # resumable: written in place, each motion atomically
    robot = load_robot(args.robot)
    steps = args.steps.split(",") if args.steps else None
    columns = (TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
               TextColumn("certified {task.fields[certified]} failed {task.fields[failed]}"),
               TimeElapsedColumn(), TimeRemainingColumn())
    failures = []
    with Progress(*columns, transient=False) as bar:
        task = bar.add_task("planning", total=None, certified=0, failed=0)

        def progress(e):
            bar.update(task, completed=e["done"], total=e["total"], certified=e["certified"], failed=e["failed"],
                       description=f"{e['job']}: {e['status']}")
            if e["status"] != "certified":
                failures.append(e["job"])
        lib = build_library(robot, args.output, steps, cost=args.cost, safety=Safety.parse(args.safety),
                            workers=args.workers, scheduler=args.scheduler, progress=progress)
    good = sum(1 for s in lib.steps.values() if s["certified"])
    print(f"library  {lib.folder} ({good}/{len(lib.steps)} steps certified, model {lib.index['model_hash']})")
    for name, entry in lib.steps.items():
        if not entry["certified"]:
            print(f"failed   {name}: {entry.get('reason')}")
    return 0 if good == len(lib.steps) else 1


def _library(args):
    from safemotion.library.store import Library
    from safemotion.robot.load import robot_from_description
    folder = args.library or default_library_path()
    lib = Library.load(folder)
    return lib, robot_from_description(lib.index["robot"])


def cmd_library_list(args) -> int:
    from safemotion.library.store import Library
    lib, robot = _library(args)
    lib = Library.load(lib.folder, robot)  # refused if built for another model; its files checked
    print(f"# Step library {lib.folder} — robot {lib.index['robot']}, model {lib.index['model_hash']}, "
          f"contact {lib.index['contact']}, cost {lib.index['cost']}\n")
    print("| step | from | to | support | swing (s) | transfer (s) | total (s) | certified |")
    print("|---|---|---|---|---|---|---|---|")
    for name, e in sorted(lib.steps.items()):
        if e["certified"]:
            print(f"| {name} | {e['from']} | {e['to']} | {e['support']} | {e['swing_duration_s']:.4f} | "
                  f"{e['transfer_duration_s']:.4f} | {e['duration_s']:.4f} | yes |")
        else:
            print(f"| {name} | {e['from']} | {e['to']} | {e['support']} | – | – | – | no: {e.get('reason')} |")
    return 0


@_staged_output()
def cmd_library_show(args) -> int:
    from pathlib import Path

    from safemotion.library.store import Library
    from safemotion.report.library import plot_step
    lib, robot = _library(args)
    lib = Library.load(lib.folder, robot)
    entry = lib.step(args.step)
    if not entry.get("certified"):
        print(f"warning: step {args.step} is NOT certified: {entry.get('reason')}", file=sys.stderr)
    out = Path(args.output)
    paths = plot_step(robot, lib, args.step, out)
    for p in paths:
        print(f"plot     {final(p)}")
    return 0


def _write_footsteps(args, robot, steps, scene, plan, extra: dict | None = None) -> int:
    """footsteps.json, walk.json, footsteps.png and summary.md of a plan, each written atomically."""
    from pathlib import Path

    from safemotion.navigate.footsteps import footsteps_dict
    from safemotion.navigate.walk import ground_paths, walk_dict
    from safemotion.report.footsteps import plot_footsteps
    from safemotion.trajectory.motion import write_json

    footsteps = {**footsteps_dict(steps, scene, plan), **(extra or {})}
    if not plan.moves:
        print("footsteps  the start is already within the goal's tolerance: no step to take")
    lines = [f"# Footstep plan: {len(plan.moves)} steps, cost {plan.cost:.4f}", "",
             f"method {plan.method}, {plan.expansions} nodes expanded, {plan.seconds * 1e3:.1f} ms; walking time "
             f"{footsteps['duration_s']:.3f} s; scene {args.scene}", "",
             "| # | step | support | landing x (m) | landing y (m) | yaw (°) | t_start (s) | t_end (s) |",
             "|---|---|---|---|---|---|---|---|"]
    for i, st in enumerate(footsteps["steps"], 1):
        x, y, yaw = st["landing_pose"]
        lines.append(f"| {i} | {st['step']} | {st['support']} | {x:.4f} | {y:.4f} | {math.degrees(yaw):.1f} | "
                     f"{st['t_start']:.3f} | {st['t_end']:.3f} |")
    walk = walk_dict(steps, scene, plan)
    walk["footsteps"] = footsteps
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "footsteps.json", footsteps)
    write_json(out / "walk.json", walk)
    plot = plot_footsteps(steps, scene, plan, out / "footsteps.png",
                          paths=ground_paths(robot, walk) if plan.moves else None,
                          targets=(extra or {}).get("targets"))
    with atomic_path(out / "summary.md") as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    print(f"footsteps  {len(plan.moves)} steps, cost {plan.cost:.4f} ({plan.method}, {plan.expansions} expansions, "
          f"{plan.seconds * 1e3:.1f} ms)")
    print(f"files      {final(out / 'footsteps.json')}, {final(out / 'walk.json')}, {final(plot)}, "
          f"{final(out / 'summary.md')}")
    if plan.moves and not args.no_report:
        from safemotion.report.report import report_walk_file
        print(f"report     {final(report_walk_file(robot, walk, out, out)['report'])}")
    return 0


def _scene_and_steps(args):
    from safemotion.navigate.footsteps import StepSet
    from safemotion.navigate.scene import load_scene
    from safemotion.certify.constraints import Safety
    lib, robot = _library(args)
    scene = load_scene(args.scene)
    if scene.robot != robot.name:
        raise SafeMotionError(f"the scene is for robot {scene.robot!r}, the library for {robot.name!r}")
    lib = type(lib).load(lib.folder, robot)
    lib.require(Safety.parse(args.safety))
    for line in lib.demoted:
        print(f"warning: {line}: not used", file=sys.stderr)
    return robot, scene, StepSet(robot, lib)


@_staged_output()
def cmd_walk(args) -> int:
    from safemotion.navigate.footsteps import astar, tree_search

    robot, scene, steps = _scene_and_steps(args)
    if args.method == "tree":
        plan = tree_search(steps, scene, depth=args.depth)
    elif args.method == "directional":  # the thesis's §6.4 rule towards the fixed goal (+ our fallback)
        from safemotion.errors import InfeasibleTask
        from safemotion.navigate.follow import follow
        if scene.goal is None:
            raise SafeMotionError("--method directional needs a scene with a 'goal' (a moving target: `follow`)")
        run = follow(steps, scene, fallback=True, max_steps=args.max_steps)
        if not run.reached:
            raise InfeasibleTask(f"the directional rule did not reach the goal: {run.reason}")
        plan = run.plan
    elif args.method == "mha":
        from safemotion.navigate.mha import GUIDE_FACTOR, mha_star
        bound = args.weight if args.weight > 1.0 else 2.0
        w2 = min(GUIDE_FACTOR, bound)
        plan = mha_star(steps, scene, w1=bound / w2, w2=w2, max_expansions=args.max_expansions,
                        deadline_s=args.deadline_s)
    else:
        plan = astar(steps, scene, weight=args.weight, max_expansions=args.max_expansions,
                     deadline_s=args.deadline_s)
    return _write_footsteps(args, robot, steps, scene, plan)


@_staged_output()
def cmd_follow(args) -> int:
    import numpy as np

    from safemotion.errors import InfeasibleTask
    from safemotion.navigate.follow import follow

    robot, scene, steps = _scene_and_steps(args)
    run = follow(steps, scene, fallback=not args.plain, max_steps=args.max_steps)
    if not run.reached:
        raise InfeasibleTask(f"the target was not reached after {len(run.plan.moves)} steps: {run.reason}")
    d = np.array(run.decisions_s or [0.0]) * 1000
    print(f"following  target reached in {len(run.plan.moves)} steps (the short-horizon search took over "
          f"{run.fallbacks} times; {run.waits} steps in place while it ran)")
    print(f"decisions  median {np.median(d):.2f} ms, max {d.max():.2f} ms")
    return _write_footsteps(args, robot, steps, scene, run.plan,
                            {"targets": [[float(v) for v in t] for t in run.targets], "fallbacks": run.fallbacks,
                             "steps_in_place": run.waits, "decision_ms": {"median": float(np.median(d)),
                                                                         "max": float(d.max())}})


def build_parser() -> argparse.ArgumentParser:
    from safemotion.certify.constraints import MAX_INTERVALS
    from safemotion.navigate.follow import MAX_STEPS
    from safemotion.navigate.footsteps import MAX_EXPANSIONS, MAX_TREE_DEPTH
    from safemotion.simulate.mjcf import MU_SCALE_RANGE, TIMESTEP_RANGE_S
    from safemotion.simulate.replay import MAX_HOLD_S, MAX_STEPS as MAX_REPLAY_STEPS
    from safemotion.tasks.kick import KICK_H_RANGE_M, KICK_X_RANGE_M
    from safemotion.trajectory.bspline import MAX_COEFFICIENTS, MIN_COEFFICIENTS

    intervals = int_range(1, MAX_INTERVALS)
    coefficients = int_range(MIN_COEFFICIENTS, MAX_COEFFICIENTS)
    ns_text = f"{MIN_COEFFICIENTS} … {MAX_COEFFICIENTS}"
    x_cm, h_cm = (finite_float(KICK_X_RANGE_M[0] * 100, KICK_X_RANGE_M[1] * 100),
                  finite_float(KICK_H_RANGE_M[0] * 100, KICK_H_RANGE_M[1] * 100, open_low=True))
    x_text = f"{KICK_X_RANGE_M[0] * 100:g} … {KICK_X_RANGE_M[1] * 100:g} cm"
    h_text = f"{KICK_H_RANGE_M[0] * 100:g} … {KICK_H_RANGE_M[1] * 100:g} cm, on the ball"
    workers = int_range(1, 1024)
    parser = argparse.ArgumentParser(prog="safemotion", description="Humanoid motions proven safe at every instant.",
                                     epilog=EXIT_CODES, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("model", help="print the robot model summary")
    _robot_args(p)
    p.set_defaults(func=cmd_model)
    p = sub.add_parser("verify", help="certify a motion file: exit 0 certified, 1 violation proven, 4 undecided "
                                      "(by default every constraint of the motion's phase, whatever the file says)")
    p.add_argument("motion", help="motion JSON file (format safemotion.motion/1)")
    p.add_argument("--intervals", type=intervals, default=None,
                   help=f"cover [0, T] by K intervals, 1 … {MAX_INTERVALS} (default: knot spans)")
    p.add_argument("--tightness", type=finite_float(1e-9, 1.0, open_low=True), default=0.005,
                   help="bisect until within this fraction of each range, in (0, 1] (default 0.005)")
    p.add_argument("--top", type=int_range(1, 1_000_000), default=15, help="rows to show, tightest first (default 15)")
    p.add_argument("--all", action="store_true", help="show every constraint")
    p.add_argument("--full", action="store_true",
                   help="settle every constraint's sign even after a violation is proven (slower on violated motions)")
    p.add_argument("--write", action="store_true", help="embed the certificate into the motion file")
    p.add_argument("--safety", "--margin", dest="safety", default=None,
                   help="certify against limits shrunk by e.g. 'tau=10%%,dq=5%%,cop=5mm,mu=90%%' "
                        "(default: the motion's own task safety; 'none' for the bare limits)")
    p.add_argument("--uncertain", default=None,
                   help="certify for every robot in e.g. 'mass=5%%,com=5mm,mu=0.4..0.6' (each body's mass and "
                        "CoM; the friction range)")
    p.add_argument("--robot", default=None,
                   help="robot description JSON ({\"urdf\": …, \"leg_joints\": […], \"soles\": {…}, …}) "
                        "instead of the file's own 'robot'")
    p.add_argument("--contact", choices=["cone", "thesis"], default="cone",
                   help="contact model to certify: cone (default: the sole's full contact wrench cone) or thesis "
                        "(ZMP + friction, no yaw moment: a partial check, labelled so)")
    p.add_argument("--only", default=None, metavar="KINDS",
                   help="check only these constraint kinds (comma-separated, e.g. q,dq,tau): a partial check, "
                        "labelled PARTIAL, never CERTIFIED")
    p.set_defaults(func=cmd_verify)
    p = sub.add_parser("plan", help="plan a certified motion and write its report (exit 0 certified, 1 not)")
    p.add_argument("task", choices=["step", "kick"], help="the task to plan")
    p.add_argument("--robot", default="hoap3", help="bundled robot (default hoap3)")
    p.add_argument("--method", choices=["exchange", "hybrid", "guaranteed", "grid"], default="exchange",
                   help="exchange (default, ours), hybrid (thesis), grid (uncertified instants, then verified), "
                        "guaranteed (thesis: interval suprema over K intervals at every evaluation; 1–3 min)")
    p.add_argument("--cost", choices=["duration", "energy"], default=None,
                   help="default: duration for the step, energy for the kick")
    p.add_argument("--grid", type=int_range(2, 1000), default=None,
                   help="grid size N, 2 … 1000 (default: 31 grid, 61 hybrid, 13 exchange)")
    p.add_argument("--intervals", type=intervals, default=48,
                   help=f"intervals K of the guaranteed method, 1 … {MAX_INTERVALS} (default 48; K = 6 stalls on the "
                        "HOAP-3 step)")
    p.add_argument("--margin", type=finite_float(0.0, 0.5), default=1e-3,
                   help="plan this fraction of each range inside its limit, 0 … 0.5 (default 0.001)")
    p.add_argument("--warm", default=None, metavar="MOTION.json",
                   help="exchange: start from this motion planned before (for this or a nearby task) and the "
                        "constraint-instants and multipliers of its plan (measured: the same step 0.11 s, a step 1 cm "
                        "longer 0.61 s, cold 0.95 s)")
    _contact_args(p)
    p.add_argument("--uncertain", default=None,
                   help="plan a motion certified for every robot in e.g. 'mass=2%%,com=2mm,mu=0.45..0.55' "
                        "(exchange method with room for it)")
    p.add_argument("--support", choices=["right", "left"], default="right")
    p.add_argument("--length-cm", type=finite_float(0.0, 50.0), default=5.0,
                   help="swing foot from −L to +L (cm, 0 … 50, default 5)")
    p.add_argument("--clearance-cm", type=finite_float(0.0, 50.0), default=1.0,
                   help="sole corners above the floor at mid-step (cm, 0 … 50, default 1)")
    p.add_argument("--coefficients", type=coefficients, default=5,
                   help=f"B-spline coefficients per joint, Ns = {ns_text} (default 5: 6 knot spans)")
    p.add_argument("--duration-s", type=finite_float(0.0, 60.0, open_low=True), default=None,
                   help="fix T (s, in (0, 60]) instead of optimising it")
    p.add_argument("--x-cm", type=x_cm, default=1.0, help=f"kick: ball this far ahead of the support toe ({x_text})")
    p.add_argument("--h-cm", type=h_cm, default=3.0, help=f"kick: impact height on the ball ({h_text})")
    p.add_argument("-o", "--output", required=True, help="output folder")
    p.add_argument("--no-report", action="store_true", help="skip report.html and motion.gif")
    p.set_defaults(func=cmd_plan)
    kick = sub.add_parser("kick", help="the kick: plan, prove a box of safe motions, re-plan fast inside it")
    ks = kick.add_subparsers(dest="kick_command", required=True)
    p = ks.add_parser("plan", help="plan the certified kick and write its report (exit 0 certified, 1 not)")
    p.add_argument("--robot", default="hoap3", help="bundled robot (default hoap3)")
    p.add_argument("--method", choices=["exchange", "hybrid"], default="exchange")
    p.add_argument("--cost", choices=["duration", "energy"], default="energy")
    p.add_argument("--support", choices=["right", "left"], default="right")
    p.add_argument("--x-cm", type=x_cm, default=1.0, help=f"ball this far ahead of the support toe ({x_text})")
    p.add_argument("--h-cm", type=h_cm, default=3.0, help=f"impact height on the ball ({h_text})")
    p.add_argument("--duration-s", type=finite_float(0.0, 60.0, open_low=True), default=None,
                   help="fix T (s, in (0, 60]), e.g. 1.5 as the atlas's box kicks (default: T optimised)")
    p.add_argument("--coefficients", type=coefficients, default=5,
                   help=f"B-spline coefficients per joint, {ns_text} (default 5)")
    _contact_args(p)
    p.add_argument("-o", "--output", required=True, help="output folder")
    p.add_argument("--no-report", action="store_true", help="skip report.html and motion.gif")
    p.set_defaults(func=cmd_kick_plan)
    p = ks.add_parser("box", help="plan a box centre and prove its feasible box (or, with --atlas, the atlas)")
    p.add_argument("--x-cm", type=x_cm, default=1.0, help=f"ball this far ahead of the support toe ({x_text}, default 1)")
    p.add_argument("--h-cm", type=h_cm, default=3.0, help=f"impact height on the ball ({h_text}, default 3)")
    p.add_argument("--atlas", action="store_true", help="build the default atlas: boxes at ATLAS_POSITIONS, then at the "
                                                          "holes of its coverage map of COVERAGE_RECTANGLE until none is "
                                                          "left (93 boxes, ~6 min on 2 workers; resumable: rerun to finish)")
    p.add_argument("--workers", type=workers, default=None, help="--atlas: local processes (default: the machine's cores)")
    p.add_argument("--scheduler", default=None, help="--atlas: Dask scheduler address (e.g. tcp://host:8786): run there")
    p.add_argument("--install", action="store_true", help="make the result the atlas `kick replan` uses by default")
    p.add_argument("-o", "--output", required=True, help="output folder")
    p.set_defaults(func=cmd_kick_box)
    p = ks.add_parser("replan", help="re-plan the kick for a moved ball inside a proven box (milliseconds); "
                                     "outside every box, a full certified re-optimisation (seconds)")
    p.add_argument("--x-cm", type=x_cm, required=True, help=f"ball this far ahead of the support toe ({x_text})")
    p.add_argument("--h-cm", type=h_cm, required=True, help=f"impact height on the ball ({h_text})")
    p.add_argument("--atlas", default=None, help="atlas JSON (default: the one shipped in the package)")
    p.add_argument("--fast-only", action="store_true", help="refuse (exit 3) a ball outside every box instead of "
                                                           "re-optimising in full")
    p.add_argument("--grow-atlas", default=None, metavar="ATLAS.json",
                   help="after a full re-plan, prove a box around this ball position (~20 s) and add it to this "
                        "user atlas (created from the --atlas one if missing): the next request nearby is fast")
    p.add_argument("-o", "--output", required=True, help="output folder")
    p.add_argument("--no-report", action="store_true", help="skip report.html and motion.gif")
    p.set_defaults(func=cmd_kick_replan)
    p = sub.add_parser("simulate", help="replay a motion in MuJoCo physics: exit 0 it stayed up, 1 it fell")
    p.add_argument("motion", nargs="+", help="motion JSON file(s): several are replayed back to back (a step's "
                                              "swing then its transfer)")
    p.add_argument("--kp", type=finite_float(0.0, 1e6), default=100.0,
                   help="joint PD stiffness (N·m/rad, 0 … 1e6, default 100)")
    p.add_argument("--kd", type=finite_float(0.0, 1e6), default=2.0,
                   help="joint PD damping (N·m·s/rad, 0 … 1e6, default 2)")
    ts_ms = (TIMESTEP_RANGE_S[0] * 1000, TIMESTEP_RANGE_S[1] * 1000)
    p.add_argument("--timestep-ms", type=finite_float(*ts_ms), default=0.1,
                   help=f"physics step (ms, {ts_ms[0]:g} … {ts_ms[1]:g}, default 0.1; a replay takes at most "
                        f"{MAX_REPLAY_STEPS:.0e} steps, ≈ 90 s)")
    p.add_argument("--mu-scale", type=finite_float(*MU_SCALE_RANGE), default=1.0,
                   help=f"floor friction = this × the robot's mu ({MU_SCALE_RANGE[0]:g} … {MU_SCALE_RANGE[1]:g})")
    p.add_argument("--hold-s", type=finite_float(0.0, MAX_HOLD_S), default=1.0,
                   help=f"hold the final posture this long (s, 0 … {MAX_HOLD_S:g}, default 1)")
    p.add_argument("--no-clip", action="store_true", help="do not clip torques at the robot's limits")
    p.add_argument("-o", "--output", required=True, help="output folder (simulation.json, simulation.png)")
    p.set_defaults(func=cmd_simulate)
    library = sub.add_parser("library", help="the library of certified steps (SPEC §6): build, list, show")
    ls = library.add_subparsers(dest="library_command", required=True)
    p = ls.add_parser("build", help="plan every step of the graph into a library folder (resumable)")
    p.add_argument("-o", "--output", required=True, help="library folder (new, empty, or a build to resume)")
    p.add_argument("--robot", default="hoap3", help="bundled robot (default hoap3)")
    p.add_argument("--steps", default=None, help="comma-separated step names (default: all 24)")
    p.add_argument("--cost", choices=["duration", "energy"], default="duration")
    p.add_argument("--safety", default=DEFAULT_SAFETY_TEXT, help="limits kept free (default tau=10%%,cop=5mm)")
    p.add_argument("--workers", type=workers, default=None, help="local processes (default: the machine's cores)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address (e.g. tcp://host:8786): run there")
    p.set_defaults(func=cmd_library_build)
    p = ls.add_parser("list", help="print the library's steps as a Markdown table")
    p.add_argument("--library", default=None, help="library folder (default: the one shipped in the package)")
    p.set_defaults(func=cmd_library_list)
    p = ls.add_parser("show", help="write a step's plots (swing + transfer)")
    p.add_argument("step", help="step name, e.g. R1-L1")
    p.add_argument("--library", default=None, help="library folder (default: the one shipped in the package)")
    p.add_argument("-o", "--output", required=True, help="output folder")
    p.set_defaults(func=cmd_library_show)
    p = sub.add_parser("walk", help="plan footsteps among obstacles with the step library (exit 0 planned, 3 refused)")
    p.add_argument("scene", help="scene JSON (format safemotion.scene/1)")
    p.add_argument("-o", "--output", required=True, help="output folder (footsteps.json, footsteps.png, summary.md)")
    p.add_argument("--method", choices=["astar", "mha", "tree", "directional"], default="astar",
                   help="astar (default: cheapest sequence), mha (obstacle-aware multi-heuristic A*, cost ≤ "
                        "--weight × optimal, default 2), tree (the thesis's exhaustive tree, --depth) or "
                        "directional (the thesis's step-by-step rule, with our short-horizon fallback)")
    p.add_argument("--max-steps", type=int_range(1, MAX_STEPS), default=200,
                   help=f"directional: give up after this many steps (1 … {MAX_STEPS}, default 200)")
    p.add_argument("--weight", type=finite_float(1.0, 100.0), default=1.0,
                   help="weighted A*: cost ≤ weight × optimal (1 … 100, default 1)")
    p.add_argument("--depth", type=int_range(1, MAX_TREE_DEPTH), default=6,
                   help=f"tree search depth limit (1 … {MAX_TREE_DEPTH}: exponential, ≈ 2 s at 12; default 6)")
    p.add_argument("--max-expansions", type=int_range(1, MAX_EXPANSIONS), default=200_000,
                   help=f"A* expansion limit (1 … {MAX_EXPANSIONS}, default 200000)")
    p.add_argument("--deadline-s", type=finite_float(0.0, 86400.0, open_low=True), default=None,
                   help="A* time limit (s, in (0, 86400]; default none)")
    p.add_argument("--library", default=None, help="library folder (default: the one shipped in the package)")
    p.add_argument("--safety", default=DEFAULT_SAFETY_TEXT,
                   help="refuse a library built with less headroom than this (default tau=10%%,cop=5mm)")
    p.add_argument("--no-report", action="store_true", help="skip report.html and motion.gif")
    p.set_defaults(func=cmd_walk)
    p = sub.add_parser("follow", help="follow a (moving) target step by step, directional rule (exit 0 reached, 3 not)")
    p.add_argument("scene", help="scene JSON (format safemotion.scene/1) with a 'target' path or a 'goal'")
    p.add_argument("-o", "--output", required=True, help="output folder (footsteps.json, walk.json, footsteps.png, summary.md)")
    p.add_argument("--plain", action="store_true", help="the thesis's rule alone: no short-horizon search when a "
                                                        "chosen step would collide")
    p.add_argument("--max-steps", type=int_range(1, MAX_STEPS), default=200,
                   help=f"give up after this many steps (1 … {MAX_STEPS}, default 200)")
    p.add_argument("--library", default=None, help="library folder (default: the one shipped in the package)")
    p.add_argument("--safety", default=DEFAULT_SAFETY_TEXT,
                   help="refuse a library built with less headroom than this (default tau=10%%,cop=5mm)")
    p.add_argument("--no-report", action="store_true", help="skip report.html and motion.gif")
    p.set_defaults(func=cmd_follow)
    p = sub.add_parser("report", help="write report.html of a motion or walk file: the robot in 3D, plots, the "
                                      "certificate table, the solver record, the replay (if simulate ran there)")
    p.add_argument("file", help="motion JSON (safemotion.motion/1) or walk JSON (safemotion.walk/1)")
    p.add_argument("-o", "--output", required=True, help="output folder (report.html, motion.gif, plots)")
    p.add_argument("--robot", default=None, help="robot description JSON instead of the file's own 'robot'")
    p.set_defaults(func=cmd_report)
    p = sub.add_parser("demo", help="plan the default certified HOAP-3 step end to end and write its report")
    p.add_argument("-o", "--output", default="safemotion-demo", help="output folder (default ./safemotion-demo)")
    p.add_argument("--no-report", action="store_true", help="skip report.html and motion.gif")
    p.set_defaults(func=cmd_demo)
    return parser


def _warnings_in_one_line() -> None:
    """safemotion's own warnings (a cache entry rebuilt, …) as one `warning:` line on stderr."""
    import warnings

    from safemotion.errors import CacheWarning
    default = warnings.showwarning
    if getattr(default, "one_line", False):
        return

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, CacheWarning):
            print(f"warning: {message}", file=sys.stderr)
        else:
            default(message, category, filename, lineno, file, line)
    show.one_line = True
    warnings.showwarning = show


def main(argv: list[str] | None = None) -> int:
    """Run a command: exit 0/1 (its verdict), 2 usage, 3 bad input or another SafeMotionError, 70 a bug (an
    unexpected exception: one line, the traceback with SAFEMOTION_DEBUG=1), 130 interrupted."""
    args = build_parser().parse_args(argv)
    _warnings_in_one_line()
    try:
        return args.func(args)
    except SafeMotionError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print("error: interrupted (nothing written)", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of stdout went away (e.g. `| head`): nothing to tell it
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except OSError as exc:  # a file that could not be read or written (disk full, permissions, …)
        where = f"{final(exc.filename)}: " if exc.filename else ""
        print(f"error: {where}{exc.strerror or exc} (nothing written)", file=sys.stderr)
        return 3
    except Exception as exc:  # noqa: BLE001 — the last resort: a bug, told in one line
        if os.environ.get("SAFEMOTION_DEBUG") == "1":
            import traceback
            traceback.print_exc()
        text = " ".join(str(exc).split())
        print(f"error: internal error (a bug — please report it): {type(exc).__name__}: {text}", file=sys.stderr)
        return INTERNAL_ERROR


if __name__ == "__main__":
    sys.exit(main())
