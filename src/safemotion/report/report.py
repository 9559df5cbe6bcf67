"""A planned motion's report folder: the motion file (with its certificate), plots and a summary."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from safemotion.model.evaluate import Evaluator
from safemotion.report.plots import plot_limits, plot_swing_foot, plot_zmp
from safemotion.robot.load import Robot
from safemotion.trajectory.motion import write_json


def planner_instants(result) -> np.ndarray | None:
    """The instants (fractions of T) the planner constrained, when it used instants."""
    solver = result.motion.solver or {}
    if "grid" not in solver:
        return None
    tau = np.linspace(0, 1, int(solver["grid"]))
    extra = [a["tau"] for a in solver.get("added", [])]
    return np.unique(np.concatenate([tau, extra])) if extra else tau


def summary_lines(result) -> list[str]:
    cert = result.certificate
    sec = result.seconds
    unit = (result.motion.cost or {}).get("unit", "")
    lines = [f"method        {result.method}",
             f"cost          {result.motion.cost['name']} = {result.cost:.6g} {unit}",
             f"duration      T = {result.motion.duration:.5f} s",
             f"certificate   {cert.status.upper()} — {len(cert.constraints)} continuous constraints × "
             f"{cert.upper.shape[1]} intervals, worst margin {cert.margins().min():.4g} % of range",
             f"iterations    {result.iterations} (IPOPT, {len(result.rounds)} round(s))",
             f"time          {sec['total']:.2f} s (IPOPT {sec['solver']:.2f}, evaluations {sec['evaluations']:.2f}, "
             f"interval analysis {sec['certification']:.2f})"]
    proven = cert.violations(proven=True)
    if proven:
        worst = ", ".join(f"{k} {v:.3g} %" for k, v in cert.worst_violation_by_kind().items())
        lines.append(f"violations    {len(proven)} limits proven exceeded between the planner's instants: {worst}")
    return lines


def write_report(robot: Robot, result, outdir: str | Path, name: str = "motion") -> dict[str, Path]:
    """Write `name`.json, zmp.png, limits.png, swing_foot.png and summary.md into `outdir`."""
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    evaluator = Evaluator.build(robot, result.motion.support)
    files = {"motion": result.motion.save(out / f"{name}.json"),
             "zmp": plot_zmp(robot, result.motion, out / "zmp.png", planner_instants(result), evaluator=evaluator),
             "limits": plot_limits(robot, result.motion, result.certificate, out / "limits.png", evaluator=evaluator),
             "swing_foot": plot_swing_foot(robot, result.motion, out / "swing_foot.png", evaluator=evaluator)}
    text = "# " + f"{result.motion.task.get('name', 'motion')} — {robot.name}\n\n```\n" + "\n".join(summary_lines(result))
    text += "\n```\n\n![ZMP](zmp.png)\n\n![limits](limits.png)\n\n![swing foot](swing_foot.png)\n"
    tmp = out / "summary.md.tmp"
    tmp.write_text(text)
    tmp.replace(out / "summary.md")
    files["summary"] = out / "summary.md"
    write_json(out / "rounds.json", {"method": result.method, "rounds": result.rounds})
    return files
