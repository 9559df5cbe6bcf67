"""Plan one continuous gait (`tasks.gait`): its swing, its transfer, a start from standing still and a stop,
each certified, every join exact; written as four motion files (`start.json`, `swing.json`, `transfer.json`,
`stop.json`). A walk is start, then (swing, transfer, mirrored swing, mirrored transfer) × n, then stop —
`gait_walk` — the mirrored motions computed exactly from the files (`tasks.gait.mirrored`)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Callable

from safemotion.errors import SafeMotionError
from safemotion.plan import methods
from safemotion.plan.problem import Problem
from safemotion.robot.load import Robot
from safemotion.tasks.gait import (
    gait_start_task,
    gait_stop_task,
    gait_swing_task,
    gait_transfer_task,
    mirrored,
)
from safemotion.trajectory.chain import check_chain
from safemotion.trajectory.motion import Motion

PARTS = ("start", "swing", "transfer", "stop")
# HOAP-3: knot spacing h = 60 ms; (T s, knot spans) per part — the swing 0.36 s, the transfer 0.72 s, 10 cm of
# swing-foot travel per step (5 cm of body travel); shorter transfers are infeasible with the swing's end
# speeds bounded (0.24 s and 0.36 s measured: IPOPT proves infeasibility)
SPANS = {"swing": 6, "transfer": 12, "start": 16, "stop": 16}
KNOT_SPACING_S = 0.06


def build_gait(
    robot: Robot,
    folder: str | Path,
    knot_spacing: float = KNOT_SPACING_S,
    spans: dict[str, int] | None = None,
    progress: Callable[[str], None] = lambda _: None,
    length: float | None = None,
) -> dict[str, Motion]:
    """Plan the gait's four motions (module docstring) and write them into `folder`; every one certified and
    the chain start, swing, transfer, mirrored swing, mirrored transfer, swing, stop joined exactly, else
    SafeMotionError and nothing written. `length` (m): the swing sole goes from `length` behind the support
    sole to `length` ahead (None: the thesis step's, scaled to the robot)."""
    spans = {**SPANS, **(spans or {})}
    motions: dict[str, Motion] = {}

    def plan(name, task):
        start = time.perf_counter()
        motions[name] = methods.exchange(Problem.build(robot, task)).motion
        progress(f"{name}: certified {motions[name].certified} ({time.perf_counter() - start:.1f} s)")
        if not motions[name].certified:
            raise SafeMotionError(f"the gait's {name} is not certified: nothing written")

    plan("swing", gait_swing_task(robot, spans["swing"] * knot_spacing, spans["swing"], length=length))
    swing = motions["swing"]
    plan("transfer", gait_transfer_task(robot, swing, spans["transfer"] * knot_spacing, spans["transfer"]))
    plan("start", gait_start_task(robot, swing, spans["start"] * knot_spacing, spans["start"]))
    plan("stop", gait_stop_task(robot, swing, spans["stop"] * knot_spacing, spans["stop"]))
    check_chain(list(gait_walk(robot, motions, 1, named=True)))
    folder = Path(folder)
    for name in PARTS:
        motions[name].save(folder / f"{name}.json")
    return motions


def load_gait(robot: Robot, folder: str | Path) -> dict[str, Motion]:
    """The four motions of a gait folder (`build_gait`), for `robot`."""
    return {name: Motion.load(Path(folder) / f"{name}.json").for_robot(robot) for name in PARTS}


def gait_walk(robot: Robot, gait: dict[str, Motion], cycles: int, named: bool = False) -> list:
    """start, (swing, transfer, mirrored swing, mirrored transfer) × `cycles`, stop: 2·cycles steps; with
    `named`, (name, motion) pairs."""
    cycle = [
        ("swing", gait["swing"]),
        ("transfer", gait["transfer"]),
        ("mirrored swing", mirrored(robot, gait["swing"])),
        ("mirrored transfer", mirrored(robot, gait["transfer"])),
    ]
    chain = [("start", gait["start"])] + cycle * cycles + [("stop", gait["stop"])]
    return chain if named else [m for _, m in chain]
