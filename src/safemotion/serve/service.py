"""The planning service's methods, on what it holds for one robot: the robot and its workspace (compiled
functions, certifiers, evaluators), its kick atlas and re-planner, its step library as a footstep graph.
Each method takes the request's params (an object) and returns a JSON-ready result; bad params raise
`InvalidInput` naming the field and what was expected. Units: m, s, rad; poses (x, y, yaw) in the scene's
world."""

from __future__ import annotations

import hashlib
import json
import math
import tempfile
import time
from pathlib import Path

import numpy as np

from safemotion.errors import InvalidInput, SafeMotionError
from safemotion.robot.load import Robot, load_robot
from safemotion.robot.workspace import Workspace

MAX_SCENES = 64  # scenes kept with their obstacle index (follow.step), oldest dropped first


def _field(params: dict, name: str, kind, required: bool = False, default=None):
    """params[name] checked to be of `kind` (a type or tuple; numbers finite), or `default`."""
    if name not in params:
        if required:
            raise InvalidInput(f"params.{name} is missing")
        return default
    v = params[name]
    if kind in (float, (int, float)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise InvalidInput(f"params.{name} must be a finite number, got {v!r}")
        return float(v)
    if not isinstance(v, kind):
        names = kind.__name__ if isinstance(kind, type) else " or ".join(k.__name__ for k in kind)
        raise InvalidInput(f"params.{name} must be a {names}, got {type(v).__name__}")
    return v


def _only(params: dict, allowed: tuple[str, ...]) -> None:
    extra = sorted(set(params) - set(allowed))
    if extra:
        raise InvalidInput(f"unexpected params {extra}; this method takes {list(allowed)}")


def _pose(params: dict, name: str) -> np.ndarray:
    v = _field(params, name, list, required=True)
    if len(v) != 3 or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
        raise InvalidInput(f"params.{name} must be [x m, y m, yaw rad], got {v!r}")
    p = np.asarray(v, float)
    if not np.all(np.isfinite(p)):
        raise InvalidInput(f"params.{name} must be finite, got {v!r}")
    return p


class Service:
    """What `safemotion serve` holds and answers (module docstring). Built once (seconds: the library, the
    atlas, the certifiers); each method then answers in milliseconds where it can."""

    def __init__(self, robot: str | Robot = "hoap3"):
        from safemotion.library.store import Library
        from safemotion.navigate.footsteps import StepSet
        from safemotion.robot.registry import bundled

        self.robot = load_robot(robot) if isinstance(robot, str) else robot
        self.workspace = Workspace(self.robot)
        try:
            spec = bundled(self.robot.name)
        except InvalidInput:  # a robot description: no shipped library or atlas
            spec = None
        self.steps = None
        if spec is not None and spec.step_library is not None and Path(spec.step_library).is_dir():
            self.steps = StepSet(self.robot, Library.load(spec.step_library, self.robot))
        self.replanner = None
        if spec is not None and spec.kick_atlas is not None:
            from safemotion.replan.kick import Atlas, Replanner
            from safemotion.tasks.kick import kick_scale

            self.replanner = Replanner(self.robot, Atlas.load(spec.kick_atlas), workspace=self.workspace)
            self.kick_scale = kick_scale(self.robot)
        self.scenes: dict[str, tuple] = {}  # sha256 of a scene document → (scene, obstacles, aim)
        self.methods = {
            "ping": self.ping,
            "verify": self.verify,
            "kick.replan": self.kick_replan,
            "walk.plan": self.walk_plan,
            "follow.step": self.follow_step,
            "plan.step": self.plan_step,
        }

    def call(self, method: str, params: dict):
        return self.methods[method](params)

    def ping(self, params: dict) -> dict:
        _only(params, ())
        return {"robot": self.robot.name, "methods": sorted(self.methods), "time": time.time()}

    def _motion(self, doc) -> object:
        """A motion document (safemotion's, or portable splines) for the service's robot."""
        from safemotion.trajectory.motion import Motion
        from safemotion.trajectory.spline import SplineMotion

        if not isinstance(doc, dict):
            raise InvalidInput(f"params.motion must be a motion document (object), got {type(doc).__name__}")
        name = doc.get("robot") if isinstance(doc.get("robot"), str) else (doc.get("robot") or {}).get("name")
        if name != self.robot.name:
            raise InvalidInput(f"the motion is for robot {name!r}; this service holds {self.robot.name!r}")
        return Motion.from_dict(doc) if "parametrisation" in doc else SplineMotion.from_dict(doc)

    def verify(self, params: dict) -> dict:
        """{"motion": document, "only"?: "q,dq,…", "contact"?: "cone"|"thesis", "safety"?: text} →
        the verdict and each constraint's worst margin (% of its range) and where (s). What is checked is
        the caller's choice (by default every constraint of the motion's phase), never the file's."""
        from safemotion.certify.certificate import certify
        from safemotion.certify.constraints import Safety
        from safemotion.certify.verify import verify_kinds

        _only(params, ("motion", "only", "contact", "safety"))
        motion = self._motion(_field(params, "motion", dict, required=True))
        contact = _field(params, "contact", str, default="cone")
        if contact not in ("cone", "thesis"):
            raise InvalidInput(f"params.contact must be 'cone' or 'thesis', got {contact!r}")
        kinds, partial = verify_kinds(motion, _field(params, "only", str), contact)
        safety = _field(params, "safety", str)
        own = (motion.task or {}).get("safety")
        limits = Safety.parse(safety) if safety is not None else Safety.from_dict(own)
        start = time.perf_counter()
        cert = certify(
            self.robot, motion, constraints=kinds, safety=limits, verdict=True, workspace=self.workspace
        )
        status = "partial" if partial and cert.certified else cert.status
        return {
            "certified": bool(cert.certified and not partial),
            "status": status,
            "partial": partial,
            "kinds": list(kinds),
            "worst": [
                {k: r[k] for k in ("constraint", "margin_pct", "upper", "argmax")} for r in cert.worst()
            ],
            "seconds": time.perf_counter() - start,
        }

    def kick_replan(self, params: dict) -> dict:
        """{"x_cm", "h_cm"}: the ball's position → the kick re-planned inside a proven box: its motion
        document, certified (the box's bound proof covers every motion in it), the solve's time (s)."""
        _only(params, ("x_cm", "h_cm"))
        if self.replanner is None:
            raise SafeMotionError(f"no kick atlas is shipped for {self.robot.name!r}")
        x = _field(params, "x_cm", float, required=True) / 100
        h = _field(params, "h_cm", float, required=True) / 100
        self.kick_scale.check(x, h, names=("x_cm", "h_cm"))
        result = self.replanner.solve(x, h)
        motion = self.replanner.motion(result, x, h)
        return {
            "motion": motion.to_dict(),
            "certified": True,
            "proof": "the bound certificate of the box that holds it (every motion of the box)",
            "box": {"x_cm": result.entry.x_m * 100, "h_cm": result.entry.h_m * 100},
            "impact_error_mm": result.position_error_m * 1e3,
            "iterations": result.iterations,
            "solve_s": result.seconds,
        }

    def _scene(self, doc) -> tuple:
        """(scene, obstacles, aim) of a scene document, kept by its SHA-256 for the next requests."""
        from safemotion.navigate.follow import Aim
        from safemotion.navigate.footsteps import Obstacles
        from safemotion.navigate.scene import scene_from_dict

        if self.steps is None:
            raise SafeMotionError(f"no step library is shipped for {self.robot.name!r}")
        if not isinstance(doc, dict):
            raise InvalidInput(f"params.scene must be a scene document (an object), got {type(doc).__name__}")
        key = hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()
        if key not in self.scenes:
            scene = scene_from_dict(doc)
            if scene.robot != self.robot.name:
                raise InvalidInput(
                    f"the scene is for robot {scene.robot!r}; this service holds {self.robot.name!r}"
                )
            obstacles = Obstacles(scene, max(self.steps.local_reach.values()))
            if len(self.scenes) >= MAX_SCENES:
                self.scenes.pop(next(iter(self.scenes)))
            self.scenes[key] = (scene, obstacles, Aim(self.steps, scene))
        return self.scenes[key]

    def walk_plan(self, params: dict) -> dict:
        """{"scene": document, "method"?: astar|mha|tree|directional (default mha), "weight"?} → the
        footsteps document (`safemotion.footsteps/1`)."""
        from safemotion.navigate.footsteps import footsteps_dict
        from safemotion.navigate.planners import plan_footsteps

        _only(params, ("scene", "method", "weight"))
        scene, _, _ = self._scene(_field(params, "scene", dict, required=True))
        method = _field(params, "method", str, default="mha")
        plan = plan_footsteps(self.steps, scene, method, weight=_field(params, "weight", float, default=1.0))
        return footsteps_dict(self.steps, scene, plan)

    def follow_step(self, params: dict) -> dict:
        """{"scene": document (its obstacles and tolerance), "pose": the loaded sole [x, y, yaw],
        "posture": its library posture, "target": [x, y]} → the next step: its name, the landing pose, the
        posture after it, its duration; or "reached" when a sole is within the tolerance of the target (a
        target inside an obstacle: of the nearest clear place, "held")."""
        from safemotion.navigate.follow import Decider, sole_distance

        _only(params, ("scene", "pose", "posture", "target"))
        scene, obstacles, aim = self._scene(_field(params, "scene", dict, required=True))
        pose = _pose(params, "pose")
        name = _field(params, "posture", str, required=True)
        if name not in self.steps.moves:
            raise InvalidInput(f"params.posture {name!r} is not a posture: {sorted(self.steps.moves)}")
        target = np.asarray(_field(params, "target", list, required=True), float)
        if target.shape != (2,) or not np.all(np.isfinite(target)):
            raise InvalidInput(f"params.target must be [x m, y m], got {params['target']!r}")
        goal = aim.goal(target)
        if sole_distance(self.steps, pose, name, goal) <= scene.tolerance_m:
            return {"reached": goal is target, "held": goal is not target, "step": None}
        decider = Decider(self.steps, scene, obstacles, fallback=True)
        move = decider.next_move(pose, name, goal, time.perf_counter(), 0)
        if move is None:
            raise SafeMotionError(decider.reason)
        from safemotion.navigate.footsteps import compose

        return {
            "reached": False,
            "held": False,
            "step": move.name,
            "support": move.support,
            "landing_pose": [float(v) for v in compose(pose, move.placement)],
            "posture": move.end,
            "duration_s": move.duration_s,
        }

    def plan_step(self, params: dict) -> dict:
        """{"length_m"?, "clearance_m"?, "duration_s"?, "support"?, "method"?, "cost"?, "warm"?: a motion
        document to start from} → the certified step: its motion document, certified, time (s)."""
        from safemotion.plan.request import PlanRequest, plan_request

        allowed = ("length_m", "clearance_m", "duration_s", "support", "method", "cost", "warm")
        _only(params, allowed)
        numbers = ("length_m", "clearance_m", "duration_s")
        options = {k: _field(params, k, float) for k in numbers if k in params}
        options.update({k: _field(params, k, str) for k in ("support", "method", "cost") if k in params})
        start = time.perf_counter()
        with tempfile.TemporaryDirectory() as folder:
            warm = None
            if "warm" in params:
                self._motion(_field(params, "warm", dict))  # checked before it is used
                warm = Path(folder) / "warm.json"
                warm.write_text(json.dumps(params["warm"]))
            result = plan_request(self.robot, PlanRequest(task="step", warm=warm, **options))
        return {
            "motion": result.motion.to_dict(),
            "certified": bool(result.motion.certified),
            "seconds": time.perf_counter() - start,
        }
