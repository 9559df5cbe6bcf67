"""Walking with the physics in the loop: each next step is chosen from where the simulated robot actually
stands, not from where the plan put it, so the errors of the steps taken do not add up.

`Live` advances one MuJoCo run motion by motion, carrying the robot's physical state over (the same
references, the same floating-point operations as `Replay.run`, so replaying the finished walk in one run
gives the same physics). `walk_in_loop` plans the footsteps to the scene's goal from the simulated support
sole's pose, takes the first step, lets the physics carry it out, reads where the soles are, and goes on —
keeping the rest of the plan while every step of it stays valid from the new pose and still reaches the goal,
planning again otherwise. Each step's landing is then planned from the actual support sole: its world
landing error is that one step's error, not the sum of all before it.

World: the scene's frame (x forward, y left, m; yaw rad); the replay's own world is the first support
sole's frame, placed at the scene's start.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import mujoco
import numpy as np

from safemotion.errors import InfeasibleTask
from safemotion.navigate.footsteps import Move, Obstacles, Plan, StepSet, compose, start_state, valid_moves
from safemotion.navigate.planners import plan_footsteps
from safemotion.navigate.scene import Scene
from safemotion.simulate.replay import Controller, Push, Replay, TorqueLaw
from safemotion.tasks.postures import posture


class Live:
    """One MuJoCo run of `replay`, advanced motion by motion (`advance`); the robot starts standing in the
    first motion's initial posture, its support sole at the replay world's origin."""

    def __init__(
        self, replay: Replay, first, controller: Controller = Controller(), push: Push | None = None
    ):
        self.replay = replay
        controller = controller.for_robot(replay.robot, replay.workspace)
        replay._servo(controller)
        self.law, self.dt = TorqueLaw(controller, replay.tau_max), replay.options.timestep_s
        first = first.for_robot(replay.robot)
        self.data = replay.start(first, replay.samples(first, self.dt)["q"][0])
        self.last: dict | None = None  # the samples of the last motion advanced through
        self.pending = None  # its final sample's references, applied when the robot goes on
        self.command = np.empty(len(replay.qpos))
        self.steps = 0  # physics steps taken: the state is at steps × dt s
        dt = self.dt  # a push as `Replay.run` applies it: from step, to step, the force (N, world)
        self.push = (
            (int(round(push.at_s / dt)), int(round((push.at_s + push.duration_s) / dt)), push.force())
            if push
            else (-1, -1, None)
        )

    def advance(self, motions: list) -> None:
        """Step the physics through `motions` (each starting in the posture the one before ends in) up to
        the instant the last one ends: its final reference is applied by the next `advance` (as `Replay.run`
        applies it, so the state read between two motions is the one its recorder reads at that instant)."""
        for motion in motions:
            piece = self.replay.samples(motion.for_robot(self.replay.robot), self.dt, self.last)
            for reference in zip(piece["q"], piece["dq"], piece["tau"]):
                if self.pending is not None:
                    self._step(*self.pending)
                self.pending = reference
            self.last = piece if self.last is None or len(piece["q"]) else self.last

    def _step(self, q_ref: np.ndarray, dq_ref: np.ndarray, ff: np.ndarray) -> None:
        """One physics step under the references of one sample."""
        replay = self.replay
        self.law.command(q_ref, dq_ref, ff, out=self.command)
        self.data.ctrl[replay.actuators] = self.command
        if self.steps == self.push[0]:
            self.data.xfrc_applied[replay.base_body, :3] = self.push[2]
        elif self.steps == self.push[1]:
            self.data.xfrc_applied[replay.base_body, :3] = 0.0
        mujoco.mj_step(replay.model, self.data)
        self.steps += 1

    def sole(self, foot: str) -> np.ndarray:
        """(x m, y m, yaw rad) of `foot`'s sole frame now, in the replay's world."""
        position, yaw = self.replay.sole_pose(self.data, foot)
        return np.array([position[0], position[1], yaw])


class Carrier:
    """Carries steps out in physics, one `Live` run: `carrier(pose, move)` takes `move` from the support
    sole at `pose` (scene world) and returns the pose the landed sole actually has once the step's transfer
    has put the robot on it. Keeps, per step, the landing `planned` from `pose` and where it `landed` (read
    at the swing's end)."""

    def __init__(
        self,
        steps: StepSet,
        scene: Scene,
        replay: Replay | None = None,
        controller: Controller = Controller(),
        push: Push | None = None,
    ):
        self.steps, self.controller, self.push = steps, controller, push
        self.replay = replay or Replay(steps.robot)
        self.origin = np.asarray(scene.start, float)  # the replay's world in the scene's
        self.live: Live | None = None
        self.planned: list[np.ndarray] = []
        self.landed: list[np.ndarray] = []

    def __call__(self, pose: np.ndarray, move: Move) -> np.ndarray:
        motions = [self.steps.library.motion(move.name, part) for part in ("swing", "transfer")]
        self.live = self.live or Live(self.replay, motions[0], self.controller, self.push)
        self.planned.append(compose(pose, move.placement))
        self.live.advance(motions[:1])
        self.landed.append(compose(self.origin, self.live.sole(move.landed)))
        self.live.advance(motions[1:])
        return compose(self.origin, self.live.sole(move.landed))

    @property
    def landing_errors_mm(self) -> np.ndarray:
        """Per step, how far (mm, horizontal) it landed from where it was planned."""
        return np.array([math.hypot(*(a[:2] - p[:2])) * 1e3 for a, p in zip(self.landed, self.planned)])

    @property
    def physics_s(self) -> float:
        return self.live.steps * self.live.dt if self.live else 0.0


@dataclass
class LoopWalk:
    """A walk carried out with the physics in the loop. `plan.poses`: the support sole's actual pose
    (scene world) before each step, then the landed sole's after the last; `carrier`: the run, with each
    landing as planned and as it came down; `replans`: how often the rest of the plan was replaced."""

    plan: Plan
    carrier: Carrier
    replans: int


def _reached(scene: Scene, pose) -> bool:
    return math.hypot(pose[0] - scene.goal[0], pose[1] - scene.goal[1]) <= scene.tolerance_m


def _still_good(steps: StepSet, obstacles: Obstacles, scene: Scene, pose, name, rest: list[Move]) -> bool:
    """Whether the moves `rest`, taken from (pose, name), are each valid and end within the goal."""
    for move in rest:
        if not valid_moves(steps, obstacles, pose, name)[steps.moves[name].index(move)]:
            return False
        pose, name = compose(pose, move.placement), move.end
    return bool(rest) and _reached(scene, pose)


def _from_here(scene: Scene, pose, name: str) -> Scene:
    start = tuple(float(v) for v in pose)
    return replace(scene, start=start, start_posture=name, support=posture(name).placed)


def walk_in_loop(
    steps: StepSet,
    scene: Scene,
    replay: Replay | None = None,
    method: str = "astar",
    max_steps: int = 200,
    progress=None,
    push: Push | None = None,
    **options,
) -> LoopWalk:
    """Walk to the scene's goal with the physics in the loop (module docstring) by the footstep planner
    `method` (`plan_footsteps`, with its `options`); `progress(line)`: called after each step. Refused
    (InfeasibleTask) when the goal cannot be planned for from where the robot stands, or is not reached in
    `max_steps`. `push`: a disturbance on the pelvis (`Push`; its world: the first support sole's frame)."""
    t0 = time.perf_counter()
    carry = Carrier(steps, scene, replay, push=push)
    obstacles = Obstacles(scene, max(steps.local_reach.values()))
    pose, name = start_state(steps, scene)
    moves, poses, rest, replans = [], [pose], [], 0
    while not _reached(scene, pose):
        if len(moves) == max_steps:
            raise InfeasibleTask(f"the goal was not reached within {max_steps} steps")
        if not _still_good(steps, obstacles, scene, pose, name, rest):
            rest = list(plan_footsteps(steps, _from_here(scene, pose, name), method, **options).moves)
            replans += 1
        move = rest.pop(0)
        pose, name = carry(pose, move), move.end
        moves.append(move)
        poses.append(pose)
        if progress is not None:
            err = carry.landing_errors_mm[-1]
            progress(f"step {len(moves)} {move.name}: landed {err:.2f} mm from where it was planned")
    cost = float(sum(m.cost for m in moves))
    plan = Plan(moves, poses, cost, f"{method} (physics in the loop)", 0, time.perf_counter() - t0)
    return LoopWalk(plan, carry, replans)


def loop_record(carrier: Carrier, replans: int | None = None) -> dict:
    """The footsteps file's `in_the_loop` record of a run: per step the landing as planned (from the support
    sole's simulated pose) and where it landed (x, y, yaw: scene world), the error (mm), re-plans."""
    out = {
        "planned_landings": [[float(v) for v in p] for p in carrier.planned],
        "landed": [[float(v) for v in p] for p in carrier.landed],
        "landing_error_mm": [float(v) for v in carrier.landing_errors_mm],
        "physics_s": carrier.physics_s,
        "frame": "scene world (m, rad); each landing planned from where the simulated support sole stood",
    }
    if replans is not None:
        out["replans"] = replans
    return out
