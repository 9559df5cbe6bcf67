"""A planning request as a user states it (the thesis's step or kick, a method, a contact model, headroom)
turned into a task, a problem and a certified plan: what `safemotion plan`, `kick plan` and `demo` run."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from safemotion.certify.constraints import DEFAULT_SAFETY, Safety
from safemotion.errors import SafeMotionError
from safemotion.plan.margins import DEFAULT_MARGIN
from safemotion.plan.methods import METHODS, plan
from safemotion.plan.problem import Problem
from safemotion.plan.result import PlanResult, Progress, quiet
from safemotion.robot.load import Robot
from safemotion.trajectory.bspline import DEFAULT_COEFFICIENTS

TASKS = ("step", "kick")
DEFAULT_COST = {"step": "duration", "kick": "energy"}
DEFAULT_INTERVALS = 48  # K of the guaranteed method (K = 6 stalls on the HOAP-3 step)


@dataclass(frozen=True)
class PlanRequest:
    """What to plan. Lengths in m, durations in s; `cost` None: the task's default (DEFAULT_COST);
    `grid` None: the method's default N; `duration_s` None: T optimised; `warm`: a motion file to start the
    exchange method from; `uncertain`: a robot family (`Uncertainty.parse` text) to certify for."""

    task: str = "step"
    method: str = "exchange"
    cost: str | None = None
    grid: int | None = None
    intervals: int = DEFAULT_INTERVALS
    margin: float = DEFAULT_MARGIN
    warm: str | Path | None = None
    contact: str = "cone"
    safety: Safety = field(default=DEFAULT_SAFETY)
    uncertain: str | None = None
    support: str = "right"
    length_m: float | None = None  # None: the task's default (HOAP-3's scaled to the robot)
    clearance_m: float | None = None
    n_coefficients: int = DEFAULT_COEFFICIENTS
    duration_s: float | None = None
    x_m: float | None = None  # None: the robot's (`tasks.kick.kick_scale`: HOAP-3's 1 cm × its leg ratio)
    h_m: float | None = None  # None: the robot's (HOAP-3's 3 cm × its leg ratio)

    def options(self) -> dict:
        """The keyword options of the method's function; refuses the combinations that do not apply."""
        if self.task not in TASKS or self.method not in METHODS:
            raise SafeMotionError(
                f"unknown task {self.task!r} or method {self.method!r}: expected one of "
                f"{TASKS} and one of {tuple(METHODS)}"
            )
        options: dict = {"margin": self.margin}
        if self.grid is not None:
            if self.method == "guaranteed":
                raise SafeMotionError("--grid does not apply to --method guaranteed (use --intervals)")
            options["n"] = self.grid
        if self.method == "guaranteed":
            options["intervals"] = self.intervals
        if self.warm is not None:
            from safemotion.trajectory.motion import Motion

            if self.method != "exchange" or self.uncertain:
                raise SafeMotionError(
                    "--warm starts the exchange method (--method exchange, without --uncertain)"
                )
            options["warm"] = Motion.load(self.warm)
        if self.uncertain and self.method != "exchange":
            raise SafeMotionError("--uncertain plans with the exchange method (--method exchange)")
        return options

    def build_task(self, robot: Robot):
        """The task of this request (`tasks.step_task` or `tasks.kick_task`)."""
        cost = self.cost or DEFAULT_COST[self.task]
        if self.task == "kick":
            from safemotion.tasks.kick import kick_task

            return kick_task(
                robot,
                x=self.x_m,
                h=self.h_m,
                support=self.support,
                cost=cost,
                duration=self.duration_s,
                contact=self.contact,
                safety=self.safety,
                n_coefficients=self.n_coefficients,
            )
        from safemotion.tasks.step import step_task

        return step_task(
            robot,
            support=self.support,
            cost=cost,
            length=self.length_m,
            clearance=self.clearance_m,
            contact=self.contact,
            safety=self.safety,
            n_coefficients=self.n_coefficients,
            duration=self.duration_s,
        )


def plan_request(robot: Robot, request: PlanRequest, progress: Progress = quiet) -> PlanResult:
    """Plan and certify `request` on `robot` (compiles the model on first use; cached on disk after)."""
    options = request.options()
    problem = Problem.build(robot, request.build_task(robot))
    if request.uncertain:
        from safemotion.certify.uncertainty import Uncertainty
        from safemotion.plan.robust import robust_exchange

        options.pop("intervals", None)
        return robust_exchange(problem, Uncertainty.parse(request.uncertain), progress=progress, **options)
    return plan(problem, request.method, progress=progress, **options)
