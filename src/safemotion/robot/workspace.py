"""A robot's workspace (docs/DESIGN.md, decision 14: Pinocchio's Model/Data split): the long-lived objects
built for one robot — certifiers, evaluators, swept-footprint certifiers, solved postures — held by the
caller, not in module globals. Each layer keeps its own entries in it, under keys that start with the
layer's name ("certify…", "postures…"); this module knows none of them, so no layer imports another
through it.

A function that uses entries takes `workspace: Workspace | None = None` and, given None, builds a temporary
one (nothing is shared between calls then); a caller that calls it many times holds one and passes it."""

from __future__ import annotations

from typing import Callable, Hashable, TypeVar

from safemotion.errors import InvalidInput
from safemotion.robot.identity import model_hash
from safemotion.robot.load import Robot

T = TypeVar("T")


class Workspace:
    """The entries built for `robot`; they live as long as the workspace (it holds the robot too)."""

    def __init__(self, robot: Robot) -> None:
        if not isinstance(robot, Robot):
            raise InvalidInput(f"a workspace is built for a Robot (load_robot), got {type(robot).__name__}")
        self.robot = robot
        self._entries: dict[Hashable, object] = {}

    @classmethod
    def of(cls, robot: Robot, workspace: Workspace | None) -> Workspace:
        """`workspace` when it is `robot`'s (the same object, or the same model: `model_hash`), a new
        temporary workspace when None; `InvalidInput` for another robot's."""
        if workspace is None:
            return cls(robot)
        if workspace.robot is not robot and model_hash(workspace.robot) != model_hash(robot):
            raise InvalidInput(
                f"this workspace is for robot {workspace.robot.name!r} (model "
                f"{model_hash(workspace.robot)}), not {robot.name!r} ({model_hash(robot)})"
            )
        return workspace

    def cached(self, key: Hashable, factory: Callable[[], T]) -> T:
        """The entry `key`, made by `factory()` the first time it is asked for."""
        if key not in self._entries:
            self._entries[key] = factory()
        return self._entries[key]  # type: ignore[return-value]

    def clear(self) -> None:
        """Forget every entry (they are rebuilt on demand)."""
        self._entries.clear()

    def __len__(self) -> int:
        return len(self._entries)

    def __repr__(self) -> str:
        return f"Workspace({self.robot.name!r}, {len(self)} entries)"
