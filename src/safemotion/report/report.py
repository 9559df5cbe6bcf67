"""A planned motion's report folder: the motion file (with its certificate), plots, a summary, and the
page a person opens first — `report.html` (the robot moving in 3D beside all of it) — and `motion.gif`."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from safemotion.certify.certificate import Certificate
from safemotion.io import FORMATS, read_document, write_document, write_text
from safemotion.model.evaluate import motion_evaluator
from safemotion.report.library import plot_double_support
from safemotion.report.plots import plot_limits, plot_swing_foot, plot_zmp
from safemotion.robot.load import Robot
from safemotion.trajectory.motion import Motion


def planner_instants(result) -> np.ndarray | None:
    """The instants (fractions of T) the planner constrained, when it used instants (`result`: a plan
    result or a motion)."""
    solver = getattr(result, "motion", result).solver or {}
    if "grid" not in solver:
        return None
    tau = np.linspace(0, 1, int(solver["grid"]))
    extra = [a["tau"] for a in solver.get("added", [])]
    return np.unique(np.concatenate([tau, extra])) if extra else tau


def summary_lines(result) -> list[str]:
    cert = result.certificate
    sec = result.seconds
    unit = (result.motion.cost or {}).get("unit", "")
    lines = [
        f"method        {result.method}",
        f"cost          {result.motion.cost['name']} = {result.cost:.6g} {unit}",
        f"duration      T = {result.motion.duration:.5f} s",
        f"certificate   {cert.status.upper()} — {len(cert.constraints)} continuous constraints × "
        f"{cert.upper.shape[1]} intervals, worst margin {cert.margins().min():.4g} % of range",
        f"iterations    {result.iterations} (IPOPT, {len(result.rounds)} round(s))",
        f"time          {sec['total']:.2f} s (IPOPT {sec['solver']:.2f}, evaluations "
        f"{sec['evaluations']:.2f}, interval analysis {sec['certification']:.2f})",
    ]
    proven = cert.violations(proven=True)
    if proven:
        worst = ", ".join(f"{k} {v:.3g} %" for k, v in cert.worst_violation_by_kind().items())
        lines.append(
            f"violations    {len(proven)} limits proven exceeded between the planner's instants: {worst}"
        )
    return lines


CAPTIONS = {
    "zmp": "ZMP against the support sole: samples, the planner's instants and the certified interval "
    "bounds (boxes)",
    "limits": "torques and joint speeds against their limits, with each constraint's certified worst bound "
    "per interval",
    "swing_foot": "the swing sole's path (sagittal plane) and its lowest corner above the floor",
    "double_support": "double support: ZMP and each foot's CoP against both soles; the 8 corner forces "
    "and the load ramp K",
}


def motion_plots(
    robot: Robot,
    motion: Motion,
    certificate: Certificate | None,
    out: Path,
    instants: np.ndarray | None = None,
) -> dict[str, Path]:
    """The plots of one motion: single support — zmp, limits, swing_foot; double support —
    double_support and limits (each evaluated by the motion's own model)."""
    evaluator = motion_evaluator(robot, motion.support, motion.task, motion.trajectory.coefficients.shape[1])
    files = {}
    if (motion.task or {}).get("phase") == "double":
        files["double_support"] = plot_double_support(robot, motion, out / "double_support.png")
    else:
        files["zmp"] = plot_zmp(robot, motion, out / "zmp.png", instants, evaluator=evaluator)
        files["swing_foot"] = plot_swing_foot(robot, motion, out / "swing_foot.png", evaluator=evaluator)
    if certificate is not None:
        files["limits"] = plot_limits(robot, motion, certificate, out / "limits.png", evaluator=evaluator)
    return files


def write_views(
    robot: Robot,
    motion: Motion,
    certificate: Certificate | None,
    out: Path,
    summary: list[str],
    plots: dict[str, Path],
    solver: dict | None = None,
    captions: dict[str, str] | None = None,
    source: Path | None = None,
    gif: bool = True,
) -> dict[str, Path]:
    """report.html (3D view, plots, certificate table, solver record, replay if any) and motion.gif."""
    from safemotion.report.gif import write_gif
    from safemotion.report.html_report import write_motion_html
    from safemotion.report.viewer3d import Placed
    from safemotion.tasks.postures import sole_polygon

    captions = {**CAPTIONS, **(captions or {})}
    listed = [(path, captions.get(key, key)) for key, path in plots.items()]
    files = {"report": write_motion_html(robot, motion, certificate, out, listed, summary, solver, source)}
    if gif:
        files["animation"] = write_gif(
            robot,
            [Placed(motion, np.zeros(3), 0.0)],
            out / "motion.gif",
            floor=[sole_polygon(robot, motion.support)],
            title=(motion.task or {}).get("name", "motion"),
        )
    return files


def write_report(
    robot: Robot,
    result,
    outdir: str | Path,
    name: str = "motion",
    html: bool = True,
    extra_plots: dict[str, Path] | None = None,
) -> dict[str, Path]:
    """Write `name`.json, the plots, summary.md, rounds.json and (unless html=False) report.html and
    motion.gif into `outdir`."""
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    files = {"motion": result.motion.save(out / f"{name}.json")}
    plots = motion_plots(robot, result.motion, result.certificate, out, planner_instants(result))
    files.update(plots)
    text = (
        "# "
        + f"{result.motion.task.get('name', 'motion')} — {robot.name}\n\n```\n"
        + "\n".join(summary_lines(result))
    )
    text += "\n```\n\n" + "\n\n".join(f"![{k}]({p.name})" for k, p in plots.items()) + "\n"
    files["summary"] = write_text(out / "summary.md", text)
    record = {"method": result.method, "rounds": result.rounds}
    write_document(out / "rounds.json", "rounds", record)
    if html:
        files.update(
            write_views(
                robot,
                result.motion,
                result.certificate,
                out,
                summary_lines(result),
                {**plots, **(extra_plots or {})},
                {**record, "solver": result.motion.solver, "seconds": result.seconds},
            )
        )
    return files


def motion_summary(motion: Motion, certificate: Certificate | None) -> list[str]:
    """The summary of a motion read from its file (no planner run at hand)."""
    cost = motion.cost or {}
    lines = [
        f"task          {(motion.task or {}).get('name', 'motion')} "
        f"({(motion.task or {}).get('phase', 'single')} support on the {motion.support} sole)",
        f"duration      T = {motion.duration:.5f} s",
    ]
    if cost:
        lines.append(
            f"cost          {cost.get('name')} = {cost.get('value', float('nan')):.6g} {cost.get('unit', '')}"
        )
    if certificate is not None:
        lines.append(
            f"certificate   {certificate.status.upper()} — {len(certificate.constraints)} continuous "
            f"constraints × {certificate.upper.shape[1]} intervals, worst margin "
            f"{certificate.margins().min():.4g} % of range"
        )
    return lines


def report_motion_file(
    robot: Robot,
    motion: Motion,
    data: dict,
    outdir: str | Path,
    source: Path | None = None,
    refresh: bool = False,
) -> dict[str, Path]:
    """Plots, report.html and motion.gif of a motion file; its embedded certificate, or one computed now.
    `refresh`: the plots and GIF in `outdir` are this motion's (written by `plan` just before): rewrite
    report.html only (to add the replay)."""
    from safemotion.certify.binding import required_kinds, status
    from safemotion.certify.certificate import certify
    from safemotion.certify.constraints import Safety

    standing = status(robot, data, motion)
    if standing.certified:
        cert, origin = (
            Certificate.from_dict(data["certificate"]),
            "embedded in the file, bound to its content (SHA-256)",
        )
    else:  # what the file claims does not count: prove it now, every required constraint
        task = motion.task or {}
        cert = certify(
            robot, motion, constraints=required_kinds(motion), safety=Safety.from_dict(task.get("safety"))
        )
        origin = f"computed now — the file's own does not count: {standing.reason}"
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    if refresh:
        plots = {k: out / f"{k}.png" for k in CAPTIONS if (out / f"{k}.png").exists()}
    else:
        plots = motion_plots(robot, motion, cert, out, planner_instants(motion))
    summary = motion_summary(motion, cert) + [f"              certificate {origin}"]
    return {
        **plots,
        **write_views(
            robot, motion, cert, out, summary, plots, motion.solver, source=source, gif=not refresh
        ),
    }


def report_walk_file(
    robot: Robot, walk: dict, outdir: str | Path, folder: Path | None = None
) -> dict[str, Path]:
    """report.html and motion.gif of a walk file (its footsteps.png from `folder` if there)."""
    from safemotion.report.footsteps import plot_walk_timeline
    from safemotion.report.gif import write_gif
    from safemotion.report.html_report import walk_pieces, write_walk_html
    from safemotion.report.viewer3d import Placed, to_world
    from safemotion.tasks.postures import sole_polygon

    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    fs = walk["footsteps"]
    plots = [(out / "walk_timeline.png", "the planned CoM and ZMP of the whole walk against time")]
    plot_walk_timeline(robot, walk, plots[0][0])
    for where in (out, folder):
        if where is not None and (Path(where) / "footsteps.png").exists():
            plots.insert(
                0,
                (
                    Path(where) / "footsteps.png",
                    "top view: obstacles (+ margin), footprints, the swings' "
                    "certified swept footprints, CoM and ZMP",
                ),
            )
            break
    from safemotion.navigate.walk import walk_standing

    standings = walk_standing(robot, walk)
    bad = [f"{step} {part}: {st.reason}" for step, part, st in standings if not st.certified]
    summary = [
        f"walk          {len(walk['steps'])} steps, {fs.get('duration_s', 0):.3f} s, cost "
        f"{fs.get('cost', 0):.4f} ({fs.get('method')})",
        f"library       {walk.get('library')} (model {walk.get('library_model_hash')})",
        f"certificates  {len(standings) - len(bad)}/{len(standings)} motions certified (each the content of "
        "its library file, bound to its certificate by SHA-256)"
        + ("" if not bad else "; NOT certified: " + "; ".join(bad[:5])),
    ]
    html = write_walk_html(robot, walk, out, plots, summary, standings)
    pieces = [Placed(p.motion.for_robot(robot), p.pose, p.t0) for p in walk_pieces(walk)]
    floor = [
        to_world(
            st["landing_pose"],
            np.c_[sole_polygon(robot, "left" if st["support"] == "right" else "right"), np.zeros(4)],
        )[:, :2]
        for st in fs["steps"]
    ]
    gif = write_gif(robot, pieces, out / "motion.gif", floor=floor, title="walk")
    return {"timeline": plots[-1][0], "report": html, "animation": gif}


def report_plan_file(data: dict, path, outdir: str | Path, robot_file: str | None = None) -> dict[str, Path]:
    """report.html of a walk document of any planner (`report.plan_walk`): every phase verified against
    the document's own safety margins, every violation marked."""
    from safemotion.certify.constraints import Safety
    from safemotion.certify.schedule import parse_plan
    from safemotion.certify.walk import verify_plan
    from safemotion.report.plan_walk import write_plan_report

    plan = parse_plan(data, path, robot_file)
    checked = verify_plan(plan, safety=Safety.from_dict(data.get("safety")), full=True)
    Path(outdir).mkdir(parents=True, exist_ok=True)
    return write_plan_report(plan.robot, checked, outdir)


def report_file(
    path: str | Path, outdir: str | Path, robot_file: str | None = None, refresh: bool = False
) -> dict[str, Path]:
    """report.html (and plots, motion.gif) of a motion or walk file, into `outdir`, on the robot the file
    names (or the description `robot_file`). `refresh`: as in `report_motion_file`."""
    from safemotion.certify.verify import file_robot
    from safemotion.errors import SafeMotionError
    from safemotion.navigate.walk import walk_motions

    data = read_document(path, ("motion", "walk", "plan"))
    fmt = data.get("format", FORMATS["motion"])
    if fmt == FORMATS["plan"]:
        return report_plan_file(data, path, outdir, robot_file)
    try:
        if fmt == FORMATS["walk"]:
            robot = file_robot(walk_motions(data)[0][0].robot, path, None, robot_file)
            return report_walk_file(robot, data, outdir, Path(path).parent)
        if "splines" in data and "parametrisation" not in data:
            raise SafeMotionError(
                f"{str(path)!r} holds portable splines only: `verify` certifies it, the report "
                "needs a safemotion motion file (with 'parametrisation')"
            )
        motion = Motion.from_dict(data)
    except (KeyError, TypeError, IndexError) as exc:
        raise SafeMotionError(
            f"{str(path)!r} is not a valid {fmt} file: missing or malformed field {exc}"
        ) from exc
    robot = file_robot(motion.robot, path, data.get("fixed_joints") or None, robot_file)
    return report_motion_file(robot, motion.for_robot(robot), data, outdir, Path(path).parent, refresh)
