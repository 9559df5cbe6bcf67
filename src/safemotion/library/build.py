"""Build the step library: one certified swing per step of the graph and one certified transfer per posture
a step ends in, planned in parallel (`library.executor`), written atomically, resumable.

A job is plain data (robot description, what to plan, cost, safety); `plan_job` runs it in any process —
a local worker or a Dask worker — and returns the motion as a dict, or the reason it failed. Only the
calling process writes files: each motion file atomically, then the index. A restarted build skips every
motion already certified on disk for the same robot model and settings.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import sys
import time
from contextlib import contextmanager
from dataclasses import replace
from functools import partial
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from safemotion.certify.constraints import DEFAULT_SAFETY, Safety
from safemotion.errors import InvalidInput, SafeMotionError
from safemotion.io import json_ready, parse_document, write_document
from safemotion.library.executor import run_jobs
from safemotion.library.store import INDEX, Library, model_hash
from safemotion.robot.load import Robot, robot_from_description
from safemotion.robot.workspace import Workspace
from safemotion.tasks.postures import (
    PELVIS_YAW_FRACTION,
    geometry,
    placement,
    postures,
    stance,
    stance_bounds,
    step_graph,
)
from safemotion.tasks.postures import step as step_named
from safemotion.trajectory.motion import Motion


def jobs_for(
    robot: Robot,
    steps: list[str],
    cost: str = "duration",
    safety: Safety = DEFAULT_SAFETY,
    n_coefficients: int = 5,
) -> list[dict]:
    """The swing of every step in `steps` and the transfer of every posture they end in."""
    base = {
        "robot": robot.description,
        "cost": cost,
        "safety": safety.to_dict(),
        "n_coefficients": n_coefficients,
    }
    out, transfers = [], []
    for name in steps:
        s = step_named(name)
        out.append({**base, "kind": "swing", "name": name, "file": f"motions/swing_{name}.json"})
        if s.end.name not in transfers:
            transfers.append(s.end.name)
    out += [{**base, "kind": "transfer", "name": p, "file": f"motions/transfer_{p}.json"} for p in transfers]
    return out


def job_task(job: dict, workspace: Workspace | None = None):
    """(robot, the task a job plans: swing of a step, or transfer of a posture), its postures kept in
    `workspace` (then the workspace's robot, which must be the job's; default: a new one)."""
    from safemotion.tasks.walk import swing_task, transfer_task

    if workspace is not None and workspace.robot.description != job["robot"]:
        raise InvalidInput(
            f"job for robot {job['robot']!r} given the workspace of {workspace.robot.description!r}"
        )
    ws = workspace or Workspace(robot_from_description(job["robot"]))
    make = swing_task if job["kind"] == "swing" else transfer_task
    s = (
        step_named(job["name"])
        if job["kind"] == "swing"
        else next(v for v in step_graph().values() if v.end.name == job["name"])
    )
    return ws.robot, make(
        ws.robot,
        s,
        cost=job["cost"],
        n_coefficients=job["n_coefficients"],
        safety=Safety.from_dict(job["safety"]),
        workspace=ws,
    )


def plan_job(job: dict, workspace: Workspace | None = None) -> dict:
    """Plan and certify one job (exchange method): {"status": "certified"|"failed", "motion", "reason",
    "seconds"}. Any process runs it; the building process passes its `workspace` (the postures solved)."""
    from safemotion.plan.methods import exchange
    from safemotion.plan.problem import Problem

    start = time.perf_counter()
    try:
        robot, task = job_task(job, workspace)
        # a transfer's first guess matters (local infeasibility): the closed-chain IK path, then a
        # straight line
        attempts = [task] + ([replace(task, initial_path=None)] if task.initial_path is not None else [])
        for i, attempt in enumerate(attempts):
            try:
                result = exchange(Problem.build(robot, attempt))
                if result.certified or i == len(attempts) - 1:
                    break
            except SafeMotionError:
                if i == len(attempts) - 1:
                    raise
    except InvalidInput as exc:
        return {
            "status": "failed",
            "motion": None,
            "reason": str(exc),
            "seconds": time.perf_counter() - start,
        }
    except Exception as exc:  # a solver failure in a worker: reported, never written as a result
        return {
            "status": "failed",
            "motion": None,
            "reason": f"{type(exc).__name__}: {exc}",
            "seconds": time.perf_counter() - start,
        }
    seconds = time.perf_counter() - start
    if not result.certified:
        worst = ", ".join(
            f"{v['constraint']} {v['margin_pct']:.3g} %" for v in result.certificate.violations()[:3]
        )
        return {"status": "failed", "motion": None, "reason": f"not certified ({worst})", "seconds": seconds}
    return {"status": "certified", "motion": result.motion.to_dict(), "reason": "", "seconds": seconds}


def _proven_entry(folder: Path, job: dict, ws: Workspace) -> dict | None:
    """The index entry of this job's file as it is on disk — its certificate bound to its content and
    certified, for exactly the task this job would plan (same postures, bounds, safety) — or None."""
    from safemotion.certify.binding import status

    path = folder / job["file"]
    if not path.is_file():
        return None
    raw = path.read_bytes()
    try:
        data = parse_document(raw, "motion", repr(str(path)))
        m = Motion.from_dict(data)
    except InvalidInput:
        return None
    robot, task = job_task(job, ws)
    if not status(robot, data, m).certified:
        return None
    c = m.trajectory.coefficients
    ends = np.asarray(task.fixed_ends, float)
    same = (
        m.task == json_ready(task.describe())
        and c.shape[1] == job["n_coefficients"]
        and c.shape[0] == ends.shape[1]
        and np.abs(c[:, 0] - ends[0]).max() <= 1e-9
        and np.abs(c[:, -1] - ends[1]).max() <= 1e-9
    )
    if not same or not isinstance(m.cost, dict):
        return None
    return {
        "file": job["file"],
        "status": "certified",
        "reason": "",
        "cost": m.cost.get("value"),
        "duration": m.duration,
        "sha256": hashlib.sha256(raw).hexdigest(),
    }


def _still_on_disk(folder: Path, entry) -> bool:
    """An index entry of an earlier build still true of the folder: a failure, or the very file it hashed."""
    if not isinstance(entry, dict) or not isinstance(entry.get("file"), str):
        return False
    if entry.get("status") != "certified":
        return True
    path = folder / entry["file"]
    return path.is_file() and hashlib.sha256(path.read_bytes()).hexdigest() == entry.get("sha256")


LOCK = ".build.lock"  # inside the library folder: one build writes into a folder at a time


@contextmanager
def locked(folder: Path, on_wait: Callable[[str], None]) -> Iterator[None]:
    """Hold the folder's build lock (fcntl, released by the kernel if the holder dies); wait for another
    build holding it, telling `on_wait` once."""
    folder.mkdir(parents=True, exist_ok=True)
    fd = os.open(folder / LOCK, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            on_wait(f"another build is writing into {str(folder)!r}: waiting for it to finish")
            fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


def tell_waiting(message: str) -> None:
    print(f"library build: {message}", file=sys.stderr, flush=True)


def _step_entry(s, swing: dict | None, transfer: dict | None) -> dict:
    """The index entry of step `s` from the entries of its swing and its end posture's transfer:
    certified with cost and durations (s) when both are, else the reasons they are not."""
    ok = bool(swing and transfer and swing["status"] == transfer["status"] == "certified")
    entry = {
        "from": s.start.name,
        "to": s.end.name,
        "support": s.support,
        "swing_foot": s.swing,
        "swing": swing["file"] if swing and swing["status"] == "certified" else None,
        "transfer": transfer["file"] if transfer and transfer["status"] == "certified" else None,
        "certified": ok,
    }
    if ok:
        entry.update(
            cost=swing["cost"] + transfer["cost"],
            duration_s=swing["duration"] + transfer["duration"],
            swing_duration_s=swing["duration"],
            transfer_duration_s=transfer["duration"],
        )
    else:
        entry["reason"] = (
            "; ".join(m["reason"] for m in (swing, transfer) if m and m["status"] != "certified")
            or "not built yet"
        )
    return entry


def _step_entries(motions: dict) -> dict:
    """{step name: index entry} of every step of the graph whose swing is among `motions`."""
    graph = step_graph()
    steps = {}
    for name, s in graph.items():
        swing, transfer = (
            motions.get(f"motions/swing_{name}.json"),
            motions.get(f"motions/transfer_{s.end.name}.json"),
        )
        if swing is None:  # not asked for (a subset build)
            continue
        steps[name] = _step_entry(s, swing, transfer)
    return steps


def _posture_entries(robot: Robot, table: dict, ws: Workspace) -> dict:
    """{posture name: its parameters, placement (m, rad; support sole frame) and its two stances (q rad,
    CoM m, pelvis height m, static torque ratio)}."""
    pose = {}
    for name, p in table.items():
        x, y, yaw = placement(robot, p, ws)
        length, gap, turn = geometry(robot, p)  # Table 6.1 scaled to the robot
        pose[name] = {
            "number": p.number,
            "support": p.support,
            "L_m": length,
            "gap_m": gap,
            "alpha_rad": turn,
            "placement": {"x_m": x, "y_m": y, "yaw_rad": yaw},
            "stances": {},
        }
        for loaded in ("support", "placed"):
            st = stance(robot, name, loaded, ws)
            pose[name]["stances"][loaded] = {
                "q": dict(zip(robot.leg_joints, st.q.tolist())),
                "com_m": st.com_m.tolist(),
                "pelvis_height_m": st.pelvis_height_m,
                "static_torque_ratio": st.torque_ratio,
            }
    return pose


def _conventions(robot: Robot) -> dict:
    """The index's `conventions`: what its fields mean."""
    margin, heights = stance_bounds(robot)
    return {
        "l": "gap between the two sole rectangles (m)",
        "frame": "support sole frame",
        "stances": "loaded on the support or the placed foot: both soles flat at the placement, "
        f"pelvis upright at {PELVIS_YAW_FRACTION} of the placed foot's yaw, its height in "
        f"{list(heights)} m, the CoM ≥ {margin} m inside the loaded "
        "sole; chosen to minimise the worst static torque / limit",
    }


def _index(
    ws: Workspace, safety: Safety, cost: str, motions: dict, seconds: float, workers, scheduler
) -> dict:
    """The library index: robot, settings, postures, steps and motion entries, and the build's record
    (`seconds` of planning)."""
    robot, table = ws.robot, postures()
    steps = _step_entries(motions)
    pose = _posture_entries(robot, table, ws)
    return {
        "robot": robot.description,
        "model_hash": model_hash(robot),
        "contact": "cone",
        "safety": safety.to_dict(),
        "cost": cost,
        "conventions": _conventions(robot),
        "rules": [
            "the support foot changes every step",
            "no two turns in a row in opposite directions",
            "no two support changes in a row",
        ],
        "postures": pose,
        "steps": steps,
        "motions": motions,
        "build": {"seconds": seconds, "workers": workers, "scheduler": scheduler},
    }


def build_library(
    robot: Robot,
    folder: str | Path,
    steps: list[str] | None = None,
    cost: str = "duration",
    safety: Safety = DEFAULT_SAFETY,
    n_coefficients: int = 5,
    workers: int | None = None,
    scheduler=None,
    progress: Callable[[dict], None] | None = None,
    on_wait: Callable[[str], None] = tell_waiting,
    workspace: Workspace | None = None,
) -> Library:
    """Plan every step of `steps` (default: the whole graph) into `folder` (see module). `progress` gets
    {"done", "total", "certified", "failed", "job", "status", "elapsed_s"} after each job. Builds into one
    folder take turns (`locked`; `on_wait` is told when this one waits); what a build keeps from the folder
    is what its files prove, and the index it writes lists every step they prove, its own and earlier ones.
    The postures are solved once, in `workspace` (default: a new one for this build)."""
    folder, ws = Path(folder), Workspace.of(robot, workspace)
    names = list(step_graph()) if steps is None else list(steps)
    for n in names:
        step_named(n)  # unknown names: a clear error before anything is written
    for p in postures():  # unreachable postures: a clear error before anything is written
        stance(robot, p, "support", ws), stance(robot, p, "placed", ws)
    if folder.exists() and not folder.is_dir():
        raise InvalidInput(f"{str(folder)!r} is a file: build into a new or empty folder")
    if (
        not (folder / INDEX).exists()
        and folder.exists()
        and any(p.name not in (LOCK, "motions") for p in folder.iterdir())
    ):
        raise InvalidInput(
            f"{str(folder)!r} exists and is not a step library: build into a new or empty folder"
        )
    with locked(folder, on_wait):  # (another build may have made it a library meanwhile: `_build` reads it)
        _build(ws, folder, names, cost, safety, n_coefficients, workers, scheduler, progress)
    return Library.load(folder, robot)


def _earlier_motions(folder: Path, robot: Robot) -> tuple[dict, dict | None]:
    """(the motion entries of the folder's index still true of its files, the index's build record), or
    ({}, None) without an index; a folder that is neither a library nor new is refused."""
    motions, previous = {}, None
    if not (folder / INDEX).exists() and any(p.name not in (LOCK, "motions") for p in folder.iterdir()):
        raise InvalidInput(
            f"{str(folder)!r} exists and is not a step library: build into a new or empty folder"
        )
    if (folder / INDEX).exists():
        old = Library.load(folder)
        if old.index.get("model_hash") != model_hash(robot):
            raise InvalidInput(
                f"{str(folder)!r} holds a library for another robot model; build into a new folder"
            )
        recorded = old.index.get("motions") if isinstance(old.index.get("motions"), dict) else {}
        motions = {k: v for k, v in recorded.items() if _still_on_disk(folder, v)}
        previous = old.index.get("build")
    return motions, previous


def _jobs_to_plan(folder: Path, jobs: list[dict], ws: Workspace, motions: dict) -> list[dict]:
    """The jobs whose files on disk do not prove them; the others' entries are recorded in `motions`."""
    todo = []
    for job in jobs:  # what the files on disk prove, not what an index says
        entry = _proven_entry(folder, job, ws)
        if entry is None:
            todo.append(job)
        else:
            motions[job["file"]] = {**motions.get(job["file"], {}), **entry}
    return todo


def _record_result(folder: Path, job: dict, result: dict) -> dict:
    """The motion entry of a planned job; a certified motion is saved to its file first (atomically)."""
    entry = {
        "file": job["file"],
        "status": result["status"],
        "reason": result["reason"],
        "seconds": result["seconds"],
    }
    if result["status"] == "certified":
        motion = Motion.from_dict(result["motion"])
        path = motion.save(folder / job["file"])
        entry.update(
            cost=motion.cost["value"],
            duration=motion.duration,
            sha256=hashlib.sha256(path.read_bytes()).hexdigest(),
        )
    return entry


def _build(
    ws: Workspace,
    folder: Path,
    names: list[str],
    cost: str,
    safety: Safety,
    n_coefficients: int,
    workers,
    scheduler,
    progress,
) -> None:
    """`build_library`'s work, under the folder's lock."""
    robot = ws.robot
    motions, previous = _earlier_motions(folder, robot)
    jobs = jobs_for(robot, names, cost, safety, n_coefficients)
    todo = _jobs_to_plan(folder, jobs, ws, motions)
    start = time.perf_counter()
    counts = {"certified": len(jobs) - len(todo), "failed": 0}
    done = counts["certified"]
    sched = None if scheduler is None else str(scheduler)
    here = workers == 1 and scheduler is None  # jobs run in this process: they share the build's workspace
    job_function = partial(plan_job, workspace=ws) if here else plan_job
    for job, result in run_jobs(job_function, todo, workers, scheduler):
        entry = _record_result(folder, job, result)
        counts[result["status"]] += 1
        done += 1
        motions[job["file"]] = entry
        elapsed = time.perf_counter() - start
        write_document(folder / INDEX, "library", _index(ws, safety, cost, motions, elapsed, workers, sched))
        if progress:
            progress(
                {
                    "done": done,
                    "total": len(jobs),
                    **counts,
                    "job": f"{job['kind']} {job['name']}",
                    "status": result["status"],
                    "elapsed_s": time.perf_counter() - start,
                }
            )
    index = _index(ws, safety, cost, motions, time.perf_counter() - start, workers, sched)
    if not todo and isinstance(
        previous, dict
    ):  # nothing planned: the record of the build that made the files
        index["build"] = previous
    write_document(folder / INDEX, "library", index)
