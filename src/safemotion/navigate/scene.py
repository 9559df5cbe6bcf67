"""Scenes (`safemotion.scene/1`): where the robot starts, where it should go, what it must not step on.

World frame: x forward, y left, z up, metres and degrees in the file (radians in code). `start` is the
pose of the support sole frame; obstacles are oriented rectangles (centre, full length along their own x,
full width, yaw); a goal is reached when a sole frame origin is within `tolerance_m` of it; a moving
target is a piecewise-linear path [[t_s, x, y], …] instead of a goal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from safemotion.errors import InvalidInput
from safemotion.io import check_kind, read_document
from safemotion.navigate.collision import inflate, rectangle
from safemotion.robot import registry

MAX_OBSTACLES = 1_000  # per scene: footsteps.png draws 1000 in ≈ 7 s (10 000: 45 s), the search is ms
MAX_TARGET_POINTS = 100_000  # points of a moving target's path


@dataclass(frozen=True)
class Target:
    """A moving target: positions (m) at times (s), linear in between, still after the last time."""

    times: np.ndarray
    points: np.ndarray  # (n, 2)

    def at(self, t: float) -> np.ndarray:
        return np.array([np.interp(t, self.times, self.points[:, i]) for i in range(2)])


@dataclass(frozen=True)
class Scene:
    robot: str
    support: str  # the foot whose sole frame is `start`
    start: tuple[float, float, float]  # x (m), y (m), yaw (rad)
    start_posture: str | None  # a library posture the robot stands in; None: feet side by side
    goal: tuple[float, float] | None
    tolerance_m: float
    target: Target | None
    obstacles: np.ndarray = field(repr=False)  # (K, 5) rectangles (x, y, yaw, half length, half width)
    margin_m: float = 0.0

    @property
    def inflated(self) -> np.ndarray:
        """The obstacles grown by the safety margin: what no footprint may touch."""
        return inflate(self.obstacles, self.margin_m)


def _is_number(v) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)


def _number(d: dict, key: str, where: str, default=None, positive: bool = False, non_negative: bool = False):
    if key not in d:
        if default is None:
            raise InvalidInput(f"scene: {where} needs {key!r}")
        return default
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise InvalidInput(f"scene: {where}.{key} must be a finite number, got {v!r}")
    if positive and v <= 0:
        raise InvalidInput(f"scene: {where}.{key} must be > 0, got {v!r}")
    if non_negative and v < 0:
        raise InvalidInput(f"scene: {where}.{key} must be ≥ 0, got {v!r}")
    return float(v)


def _start(d: dict) -> tuple[str, tuple[float, float, float], str | None]:
    """(support foot, start pose (x m, y m, yaw rad) of its sole frame, posture name or None) of `start`."""
    start = d.get("start")
    if not isinstance(start, dict):
        raise InvalidInput("scene: 'start' must be an object {support, x, y, yaw_deg[, posture]}")
    support = start.get("support", "right")
    if support not in ("right", "left"):
        raise InvalidInput(f"scene: start.support must be 'right' or 'left', got {support!r}")
    pose = (
        _number(start, "x", "start"),
        _number(start, "y", "start"),
        math.radians(_number(start, "yaw_deg", "start", default=0.0)),
    )
    posture = start.get("posture")
    if posture is not None and not isinstance(posture, str):
        raise InvalidInput(f"scene: start.posture must be a posture name, got {posture!r}")
    return support, pose, posture


def _target(t) -> tuple[Target, float]:
    """The moving target of `target` {path: [[t_s, x, y], …], tolerance_m} and its tolerance (m)."""
    if not isinstance(t, dict):
        raise InvalidInput(f"scene: 'target' must be an object {{path: [[t_s, x, y], …]}}, got {t!r}")
    raw = t.get("path")
    if (
        not isinstance(raw, list)
        or not 1 <= len(raw) <= MAX_TARGET_POINTS
        or not all(isinstance(p, list) and len(p) == 3 and all(_is_number(v) for v in p) for p in raw)
    ):
        raise InvalidInput(
            f"scene: target.path must be a list of 1 to {MAX_TARGET_POINTS} points [t_s, x, y] (numbers)"
        )
    path = np.asarray(raw, float)
    if (
        path.ndim != 2
        or path.shape[1] != 3
        or len(path) < 1
        or not np.all(np.isfinite(path))
        or np.any(np.diff(path[:, 0]) <= 0)
    ):
        raise InvalidInput("scene: target.path must be [[t_s, x, y], …], finite, times increasing")
    return Target(path[:, 0], path[:, 1:]), _number(t, "tolerance_m", "target", default=0.05, positive=True)


def _goal_or_target(d: dict) -> tuple[tuple[float, float] | None, Target | None, float]:
    """(goal (x, y) m or None, moving target or None, tolerance m): exactly one of `goal`, `target`."""
    goal = target = None
    tolerance = 0.05
    if ("goal" in d) == ("target" in d):
        raise InvalidInput(
            "scene: give exactly one of 'goal' {x, y, tolerance_m} and 'target' {path: [[t, x, y], …]}"
        )
    if "goal" in d:
        g = d["goal"]
        if not isinstance(g, dict):
            raise InvalidInput("scene: 'goal' must be an object {x, y, tolerance_m}")
        goal = (_number(g, "x", "goal"), _number(g, "y", "goal"))
        tolerance = _number(g, "tolerance_m", "goal", default=0.05, positive=True)
    else:
        target, tolerance = _target(d["target"])
    return goal, target, tolerance


def _obstacle_list(d: dict) -> list:
    """The raw `obstacles` list (default empty), refused when not a list or longer than MAX_OBSTACLES."""
    raw_obstacles = d.get("obstacles", [])
    if not isinstance(raw_obstacles, list):
        raise InvalidInput(
            f"scene: 'obstacles' must be a list of {{x, y, length, width, yaw_deg}} objects, "
            f"got {raw_obstacles!r}"
        )
    if len(raw_obstacles) > MAX_OBSTACLES:
        raise InvalidInput(f"scene: {len(raw_obstacles)} obstacles; at most {MAX_OBSTACLES} are supported")
    return raw_obstacles


def _obstacle_rectangles(raw_obstacles: list) -> np.ndarray:
    """(K, 5) rectangles (x m, y m, yaw rad, half length m, half width m) of the obstacle objects."""
    obstacles = []
    for i, o in enumerate(raw_obstacles):
        if not isinstance(o, dict):
            raise InvalidInput(f"scene: obstacles[{i}] must be an object {{x, y, length, width, yaw_deg}}")
        w = f"obstacles[{i}]"
        obstacles.append(
            rectangle(
                _number(o, "x", w),
                _number(o, "y", w),
                math.radians(_number(o, "yaw_deg", w, default=0.0)),
                _number(o, "length", w, positive=True),
                _number(o, "width", w, positive=True),
            )
        )
    return np.array(obstacles).reshape(-1, 5)


def scene_from_dict(d: dict) -> Scene:
    """Validate a scene dict (the file's JSON); every error names the bad field and what was expected."""
    check_kind(d, "scene", "scene")
    support, pose, posture = _start(d)
    goal, target, tolerance = _goal_or_target(d)
    raw_obstacles = _obstacle_list(d)
    robot = d.get("robot", registry.DEFAULT)
    if not isinstance(robot, str):
        raise InvalidInput(f"scene: 'robot' must be a robot name, got {robot!r}")
    obstacles = _obstacle_rectangles(raw_obstacles)
    return Scene(
        robot=robot,
        support=support,
        start=pose,
        start_posture=posture,
        goal=goal,
        tolerance_m=tolerance,
        target=target,
        obstacles=obstacles,
        margin_m=_number(d, "margin_m", "scene", default=0.0, non_negative=True),
    )


def load_scene(path: str | Path) -> Scene:
    return scene_from_dict(read_document(path, "scene"))
