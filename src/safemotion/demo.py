"""The main job end to end (`safemotion demo`): the thesis's HOAP-3 step planned by the exchange method under
the full contact model, certified, replayed in MuJoCo and reported, into one folder."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

from safemotion.io import write_text
from safemotion.output import final
from safemotion.plan.request import PlanRequest, plan_request
from safemotion.report.report import report_file, summary_lines, write_report
from safemotion.report.simulation import write_replay
from safemotion.robot.load import load_robot
from safemotion.robot.registry import DEFAULT as DEFAULT_ROBOT
from safemotion.simulate.files import replay_files

INTRO = (
    "safemotion demo: the HOAP-3 step of the thesis (left foot 5 cm behind → 5 cm ahead, right foot "
    "support), minimum time, planned by the exchange method and certified by interval analysis, then "
    "replayed in MuJoCo physics."
)
STEP_ELSEWHERE = (
    "the thesis's step scaled to the robot's leg and sole (`robot/proportions.py`), minimum time, planned by "
    "the exchange method and certified by interval analysis, then replayed in MuJoCo physics."
)
REPLAY_SECTION = (
    "\n## Physics replay (MuJoCo, torques clipped at the limits, then 1 s hold)\n\n"
    "`simulation.json`\n\n![physics replay](simulation.png)\n"
)


def _quiet(message: str) -> None:
    pass


def run(
    out: str | Path,
    html: bool = True,
    echo: Callable[[str], None] = print,
    progress: Callable[[str], None] = _quiet,
    robot: str = DEFAULT_ROBOT,
) -> int:
    """Plan, certify, replay and report the demo step into `out` on `robot` (a bundled name or a description
    file; the step scaled to it), telling `echo` what it did. Returns 0 when the step is certified and stays
    up in physics, 1 otherwise."""
    out = Path(out)
    echo(INTRO if robot == DEFAULT_ROBOT else f"safemotion demo on {robot}: {STEP_ELSEWHERE}")
    robot = load_robot(robot)
    result = plan_request(robot, PlanRequest(), progress)
    progress("writing the report")
    files = write_report(robot, result, out, html=html)
    echo("\n".join(summary_lines(result)))
    for key, path in files.items():
        echo(f"{key:<13} {final(path)}")
    if not result.certified:
        return 1
    replayed = replay_files([out / "motion.json"])
    path, plot = write_replay(replayed, out)
    echo("\n".join(replayed.lines()))
    echo(f"replay          {final(path)}\nplot            {final(plot)}")
    write_text(out / "summary.md", (out / "summary.md").read_text(encoding="utf-8") + REPLAY_SECTION)
    if html:  # again, now with the replay
        page = report_file(out / "motion.json", out, refresh=True)["report"]
        echo(f"report          {final(page)}  (open it in a browser: the step in 3D, plots, certificate)")
    return 1 if replayed.simulation.fell else 0
