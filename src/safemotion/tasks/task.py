"""A motion task (docs/SPEC.md §4.2): what must hold at given instants, which continuous constraints hold
everywhere, and what to minimise.

A `Condition` is a vector quantity of the robot state (q, q̇, q̈) at a fixed fraction τ = t/T of the
motion, kept within [lower, upper] (an equality when lower == upper). Continuous constraints are kinds
of `safemotion.certify.constraints` (docs/SPEC.md §3.8); they are discretised by the planner and
certified over all of [0, T].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

import casadi as ca
import numpy as np

from safemotion.certify.constraints import ALL_KINDS, KINDS, Safety, contact_of
from safemotion.errors import InvalidInput

COSTS = ("duration", "energy")

# values (dict of model quantities as SX, see model.quantities.QUANTITIES, plus q, dq, ddq) → SX column
Quantity = Callable[[dict], ca.SX]


@dataclass(frozen=True)
class Condition:
    """lower ≤ quantity(state at t = tau·T) ≤ upper, element-wise (SI units of the quantity)."""

    name: str
    tau: float
    quantity: Quantity = field(repr=False)
    lower: tuple[float, ...]
    upper: tuple[float, ...]

    def __post_init__(self):
        if not (0.0 <= float(self.tau) <= 1.0):
            raise InvalidInput(
                f"condition {self.name!r}: tau (fraction of T) must be in [0, 1], got {self.tau!r}"
            )
        lo, hi = np.asarray(self.lower, float), np.asarray(self.upper, float)
        if lo.shape != hi.shape or np.any(np.isnan(lo)) or np.any(np.isnan(hi)) or np.any(lo > hi):
            raise InvalidInput(
                f"condition {self.name!r}: bounds must be same-length with lower ≤ upper, "
                f"got {self.lower} and {self.upper}"
            )

    @property
    def size(self) -> int:
        return len(self.lower)


def equal(name: str, tau: float, quantity: Quantity, value) -> Condition:
    v = tuple(float(a) for a in np.atleast_1d(value))
    return Condition(name, tau, quantity, v, v)


def at_least(name: str, tau: float, quantity: Quantity, value) -> Condition:
    v = tuple(float(a) for a in np.atleast_1d(value))
    return Condition(name, tau, quantity, v, tuple(math.inf for _ in v))


@dataclass(frozen=True)
class Task:
    """Everything the planner needs besides the robot: support foot, conditions, constraints, cost."""

    name: str
    support: str
    conditions: tuple[Condition, ...]
    cost: str = "duration"
    continuous: tuple[str, ...] = KINDS
    n_coefficients: int = 5
    duration_bounds: tuple[float, float] = (0.05, 5.0)  # s
    initial_posture: tuple[float, ...] | None = None  # rad, leg_joints order: the first guess
    initial_duration: float = 0.6  # s
    periodic: bool = False  # end in the start posture: q(T) = q(0) for every joint
    impact: dict[str, Any] | None = (
        None  # time (s fraction), contact point (swing sole frame), target (support sole frame)
    )
    parameters: dict[str, Any] = field(default_factory=dict)  # what the task was built from (for the file)
    safety: Safety = Safety()  # limits shrunk for the controller: torque headroom, CoP inset, friction scale
    phase: str = "single"  # "single" support (rooted at `support`) or "double" (weight moves off `support`)
    chain_target: tuple[float, ...] | None = None  # double: arriving sole position (m) + rotation row-major
    fixed_ends: tuple[tuple[float, ...], tuple[float, ...]] | None = (
        None  # q(0), q(T) (rad, leg_joints order)
    )
    initial_path: tuple[tuple[float, ...], ...] | None = (
        None  # first guess: q at evenly spaced τ (rad), fitted
    )
    ends: tuple[str, str] = ("rest", "rest")  # each end at rest or free (trajectory.bspline)
    start_points: tuple[tuple[float, float, float], ...] | None = (
        None  # a free start handed over: its three control points (rad) per joint, leg_joints order
    )
    end_points: tuple[tuple[float, float, float], ...] | None = None  # a free end to arrive in, likewise

    def __post_init__(self):
        if self.phase not in ("single", "double"):
            raise InvalidInput(f"phase must be 'single' or 'double', got {self.phase!r}")
        if (self.phase == "double") != (self.chain_target is not None):
            raise InvalidInput("a double-support task needs its chain target (and only it has one)")
        if self.fixed_ends is not None:
            ends = np.asarray(self.fixed_ends, float)
            if ends.ndim != 2 or ends.shape[0] != 2 or not np.all(np.isfinite(ends)):
                raise InvalidInput(f"fixed ends must be two finite postures, got {self.fixed_ends!r}")
        from safemotion.trajectory.bspline import FREE, check_ends

        object.__setattr__(self, "ends", check_ends(self.ends))
        for side, points, end in (
            ("start", self.start_points, self.ends[0]),
            ("end", self.end_points, self.ends[1]),
        ):
            if points is None:
                continue
            if end != FREE:
                raise InvalidInput(f"only a free {side} takes control points (this task's {side} is at rest)")
            points = np.asarray(points, float)
            if points.ndim != 2 or points.shape[1] != 3 or not np.all(np.isfinite(points)):
                raise InvalidInput(
                    f"{side} points must be three finite angles (rad) per joint, got shape {points.shape}"
                )
        if not isinstance(self.safety, Safety):
            raise InvalidInput(f"safety must be a Safety, got {self.safety!r}")
        if self.support not in ("right", "left"):
            raise InvalidInput(f"support must be 'right' or 'left', got {self.support!r}")
        if self.cost not in COSTS:
            raise InvalidInput(f"cost must be one of {COSTS}, got {self.cost!r}")
        unknown = set(self.continuous) - set(ALL_KINDS)
        if unknown:
            raise InvalidInput(
                f"unknown continuous constraint kinds {sorted(unknown)}; expected a subset of {ALL_KINDS}"
            )
        t0, t1 = self.duration_bounds
        if not (0 < t0 <= t1 < math.inf):
            raise InvalidInput(
                "duration bounds must satisfy 0 < T_min ≤ T_max (equal: a fixed duration), "
                f"got {self.duration_bounds}"
            )
        if not (t0 <= self.initial_duration <= t1):
            raise InvalidInput(
                f"initial duration {self.initial_duration} s outside the bounds {self.duration_bounds}"
            )

    def with_cost(self, cost: str) -> "Task":
        from dataclasses import replace

        return replace(self, cost=cost)

    def describe(self) -> dict[str, Any]:
        """The task as stored in a motion file's `task` field."""
        return {
            "name": self.name,
            **self.parameters,
            "support": self.support,
            "cost": self.cost,
            "continuous": list(self.continuous),
            "contact": contact_of(self.continuous),
            "safety": self.safety.to_dict(),
            "periodic": self.periodic,
            "phase": self.phase,
            "duration_bounds_s": list(self.duration_bounds),
            **({} if self.ends == ("rest", "rest") else {"ends": list(self.ends)}),
            **({"chain_target": list(self.chain_target)} if self.chain_target is not None else {}),
            **({"impact": self.impact} if self.impact else {}),
            "conditions": [
                {"name": c.name, "tau": c.tau, "lower": list(c.lower), "upper": list(c.upper)}
                for c in self.conditions
            ],
        }
