"""Build a kick atlas on the step library's machinery: one job per ball position (plan the box centre
with room, prove its feasible box — `replan.kick.box_kick`), run by local processes or a Dask cluster
(`library.executor`), each finished box written atomically into `OUT/boxes/`, resumable: a restarted
build skips every box already on disk for the same robot model and settings. Then `OUT/kick_atlas.json`.

`build_covering_atlas` repeats this until the certified coverage map (`replan.coverage`) of a rectangle
of ball positions has no hole: after each round, a box is placed at the first uncovered cell, the cells
a box usually reaches around it are set aside, and so on until every hole has a new box.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Callable

import numpy as np

from safemotion.errors import SafeMotionError
from safemotion.io import read_document, write_document
from safemotion.library.build import locked, tell_waiting
from safemotion.library.executor import run_jobs
from safemotion.library.store import model_hash
from safemotion.replan.box import box_parameters
from safemotion.replan.coverage import GRID_STEP, CoverageMap, coverage_map
from safemotion.replan.kick import (
    BOX_ROOM,
    Atlas,
    AtlasEntry,
    Replanner,
    atlas_layout,
    box_duration,
    box_kick,
)
from safemotion.robot.load import Robot, robot_from_description
from safemotion.tasks.kick import kick_scale


def atlas_jobs(
    robot: Robot,
    positions: list[tuple[float, float]],
    support: str = "right",
    duration: float | None = None,
    room: float = BOX_ROOM,
) -> list[dict]:
    """One job per ball position (m); `duration` None: the robot's (`replan.kick.box_duration`)."""
    duration = box_duration(robot) if duration is None else duration
    base = {
        "robot": robot.description,
        "model_hash": model_hash(robot),
        "support": support,
        "duration_s": duration,
        "room_rad": room,
        "parameters": box_parameters(robot.leg_joints, support)[0],
    }
    return [
        {**base, "x_m": float(x), "h_m": float(h), "file": f"boxes/x{x * 1000:+.3f}mm_h{h * 1000:.3f}mm.json"}
        for x, h in positions
    ]


def atlas_job(job: dict) -> dict:
    """Plan and prove one box (any process). {"entry": AtlasEntry dict} or {"reason": why it failed}."""
    start = time.perf_counter()
    try:
        robot = robot_from_description(job["robot"])
        _, result, before, after = box_kick(
            robot, job["x_m"], job["h_m"], job["support"], job["duration_s"], job["room_rad"]
        )
        entry = AtlasEntry(job["x_m"], job["h_m"], result.cost, after, before)
        speed = kick_scale(robot).speed
        out = {"entry": entry.sealed(robot, job["support"], job["duration_s"], speed).to_dict()}
    except SafeMotionError as exc:
        out = {"reason": f"{type(exc).__name__}: {exc}"}
    return {**out, "seconds": time.perf_counter() - start}


def _spec(job: dict) -> dict:
    return {k: v for k, v in job.items() if k != "file"}


def _done(folder: Path, job: dict) -> dict | None:
    path = folder / job["file"]
    if not path.exists():
        return None
    data = read_document(path, "kick_box")
    return data if data.get("job") == _spec(job) and "entry" in data else None


def build_atlas_parallel(
    robot: Robot,
    folder: str | Path,
    positions: list[tuple[float, float]],
    support: str = "right",
    duration: float | None = None,
    room: float = BOX_ROOM,
    workers: int | None = None,
    scheduler=None,
    progress: Callable[[dict], None] = lambda _: None,
) -> tuple[Atlas, list[dict]]:
    """(the atlas of every proven box, the failed jobs with their reasons); `OUT/kick_atlas.json` written.
    `duration` None: the robot's (`replan.kick.box_duration`); ball and impact speed: the robot's
    (`tasks.kick.kick_scale`)."""
    duration = box_duration(robot) if duration is None else duration
    folder = Path(folder)
    (folder / "boxes").mkdir(parents=True, exist_ok=True)
    jobs = atlas_jobs(robot, positions, support, duration, room)
    todo = [j for j in jobs if _done(folder, j) is None]
    failed, counts = [], {"done": len(jobs) - len(todo), "total": len(jobs), "failed": 0}
    for job, out in run_jobs(atlas_job, todo, workers, scheduler):
        counts["done"] += 1
        if "entry" in out:
            write_document(
                folder / job["file"],
                "kick_box",
                {"job": _spec(job), "entry": out["entry"], "seconds": out["seconds"]},
            )
        else:
            counts["failed"] += 1
            failed.append({**job, "reason": out["reason"]})
        progress(
            {
                **counts,
                "job": f"x = {job['x_m'] * 100:.2f} cm, h = {job['h_m'] * 100:.2f} cm",
                "status": "proven" if "entry" in out else "failed",
                "seconds": out["seconds"],
            }
        )
    entries = [AtlasEntry.from_dict(d["entry"]) for d in (_done(folder, j) for j in jobs) if d is not None]
    scale = kick_scale(robot)
    atlas = Atlas(robot.name, support, duration, scale.speed, entries, ball_diameter=scale.ball_diameter)
    atlas.save(folder / "kick_atlas.json")
    return atlas, failed


# The cells a new box is expected to cover around its centre (m): |dx| ≤ 3 mm, |dh − 0.4 dx| ≤ 1 mm (a
# box reaches a slanted band, `replan.kick.ATLAS_POSITIONS`); only a placement heuristic — the next
# round's map says what the box really covers.
_EXPECTED_REACH = (0.003, 0.001, 0.4)


def hole_positions(cover: CoverageMap, taken: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """New box centres (m, on a 0.1 mm grid) for the uncovered cells of `cover`, none within 0.2 mm of
    `taken`."""
    holes = np.argwhere(~cover.covered)
    centres = (
        np.stack(
            [
                (cover.x[holes[:, 1]] + cover.x[holes[:, 1] + 1]) / 2,
                (cover.h[holes[:, 0]] + cover.h[holes[:, 0] + 1]) / 2,
            ],
            axis=1,
        )
        if holes.size
        else np.zeros((0, 2))
    )
    left = np.ones(len(centres), bool)
    out, taken = [], [tuple(t) for t in taken]
    rx, rh, slope = _EXPECTED_REACH
    for k in np.lexsort((centres[:, 1], centres[:, 0])):
        if not left[k]:
            continue
        x, h = (round(float(v), 4) for v in centres[k])
        d = centres - (x, h)
        left &= ~((np.abs(d[:, 0]) <= rx) & (np.abs(d[:, 1] - slope * d[:, 0]) <= rh))
        if all(abs(x - a) > 2e-4 or abs(h - b) > 2e-4 for a, b in taken + out):
            out.append((x, h))
    return out


def build_covering_atlas(
    robot: Robot,
    folder: str | Path,
    rectangle=None,
    positions: list[tuple[float, float]] | None = None,
    rounds: int = 4,
    step: float = GRID_STEP,
    workers: int | None = None,
    scheduler=None,
    progress: Callable[[dict], None] = lambda _: None,
    on_round: Callable[[int, CoverageMap], None] = lambda *_: None,
) -> tuple[Atlas, list[dict]]:
    """Boxes at `positions`, then at the holes of the coverage map of `rectangle` ((x range, h range), m),
    for at most `rounds` more rounds; the atlas (with its coverage map) saved as `OUT/kick_atlas.json`.
    `rectangle`, `positions` None: the robot's (`replan.kick.atlas_layout`)."""
    layout = atlas_layout(robot)
    rectangle = layout.rectangle if rectangle is None else rectangle
    positions = list(layout.positions if positions is None else positions)
    with locked(Path(folder), tell_waiting):  # builds into one folder take turns
        for r in range(rounds + 1):
            atlas, failed = build_atlas_parallel(
                robot, folder, positions, workers=workers, scheduler=scheduler, progress=progress
            )
            atlas.coverage = coverage_map(Replanner(robot, atlas), *rectangle, step)
            atlas.save(Path(folder) / "kick_atlas.json")
            on_round(r, atlas.coverage)
            new = [] if atlas.coverage.complete or r == rounds else hole_positions(atlas.coverage, positions)
            if not new:
                return atlas, failed
            positions += new
    return atlas, failed


def one_box_atlas(robot: Robot, x: float, h: float, progress: Callable[[str], None] = print):
    """The atlas of one box: the kick centre for the ball at (x, h) m planned with room and its feasible box
    proven (`box_kick`, expanded), sealed. Returns (atlas, problem, centre result, box before, box after)."""
    problem, result, before, after = box_kick(robot, x, h, progress=progress, expand=True)
    support, duration = problem.task.support, problem.task.duration_bounds[0]
    scale = kick_scale(robot)
    entry = AtlasEntry(x, h, result.cost, after, before).sealed(robot, support, duration, scale.speed)
    atlas = Atlas(robot.name, support, duration, scale.speed, [entry], ball_diameter=scale.ball_diameter)
    return atlas, problem, result, before, after
