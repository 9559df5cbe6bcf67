"""Numeric evaluation of the model at arrays of instants (vectorised: one compiled call, no Python loop)."""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from safemotion.errors import InvalidInput
from safemotion.model.compiled import compiled
from safemotion.model.quantities import TRAJECTORY, SymbolicModel, build_model
from safemotion.robot.load import Robot, check_foot
from safemotion.robot.workspace import Workspace
from safemotion.trajectory.bspline import AT_REST
from safemotion.trajectory.motion import Motion


def _as_rows(name: str, a, n: int) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    if a.ndim == 1:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != n:
        raise InvalidInput(f"{name} must have shape (n, {n}), got {np.shape(a)}")
    if not np.all(np.isfinite(a)):
        raise InvalidInput(
            f"{name} contains NaN or infinite values (row {int(np.argwhere(~np.isfinite(a))[0, 0])})"
        )
    return a


def _stacked(f: ca.Function) -> ca.Function:
    """The same function with its outputs stacked into one column (one copy out of CasADi per call)."""
    sx = [ca.SX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(f.n_in())]
    return ca.Function(f.name() + "_stacked", sx, [ca.vertcat(*f(*sx))])


def _split(stacked: ca.DM, sizes: dict[str, int]) -> dict[str, np.ndarray]:
    rows = stacked.full().T
    out, i = {}, 0
    for name, size in sizes.items():
        out[name] = rows[:, i : i + size]
        i += size
    return out


@dataclass
class Evaluator:
    """Compiled model functions of one robot on one support foot (a workspace: build once, call often)."""

    model: SymbolicModel
    native: bool = True
    constants_input: bool = False  # the task's numbers are an input of the trajectory function (`at_times`)
    _pointwise: ca.Function | None = field(default=None, repr=False)
    _trajectory: dict[int, ca.Function] = field(default_factory=dict, repr=False)

    @staticmethod
    def build(robot: Robot, support: str = "right", native: bool = True) -> "Evaluator":
        return Evaluator(build_model(robot, check_foot(support)), native)

    def _compile(self, f: ca.Function) -> ca.Function:
        return compiled(f) if self.native else f

    def pointwise(self, q, dq, ddq, window=None) -> dict[str, np.ndarray]:
        """Every quantity of the model at rows of (q, q̇, q̈), arrays (n, 12); a double-support model also
        needs `window` (n, 1 + constants): the load K and the task's constants
        (`SymbolicModel.window_values`)."""
        n_joints = len(self.model.robot.leg_joints)
        q, dq, ddq = (_as_rows(k, v, n_joints) for k, v in (("q", q), ("dq", dq), ("ddq", ddq)))
        if not (q.shape == dq.shape == ddq.shape):
            raise InvalidInput(f"q, dq, ddq must have the same shape, got {q.shape}, {dq.shape}, {ddq.shape}")
        if self._pointwise is None:
            self._pointwise = self._compile(_stacked(self.model.pointwise))
        args = [q.T, dq.T, ddq.T]
        if self.model.window_input:
            if window is None:
                raise InvalidInput("a double-support model needs the window input (load K, constants)")
            args.append(_as_rows("window", window, self.model.window.numel()).T)
        return _split(self._pointwise(*args), self.model.sizes)

    def trajectory_function(self, n_coefficients: int, ends: tuple[str, str] = AT_REST) -> ca.Function:
        """(X, t[, constants]) → every quantity, for Ns = n_coefficients and the spline's `ends`."""
        key = (n_coefficients, tuple(ends))
        if key not in self._trajectory:
            f = _stacked(self.model.trajectory_function(n_coefficients, self.constants_input, key[1]))
            self._trajectory[key] = self._compile(f)
        return self._trajectory[key]

    def at_times(self, motion: Motion, times, constants=None) -> dict[str, np.ndarray]:
        """Every quantity (and q, q̇, q̈) of `motion` at `times` (s): arrays (len(times), size); `constants`:
        the task's numbers when they are an input (`constants_input`)."""
        if motion.support != self.model.support:
            raise InvalidInput(
                f"motion stands on the {motion.support} foot, this evaluator on the {self.model.support}"
            )
        motion = motion.for_robot(self.model.robot)  # joints mapped by name
        t = motion.trajectory._times(times)
        f = self.trajectory_function(motion.trajectory.coefficients.shape[1], motion.trajectory.ends)
        args = [motion.parameters, t[None, :]]
        if self.constants_input:
            if constants is None:
                raise InvalidInput("this evaluator takes the task's constants as an input: give them")
            args.append(np.asarray(constants, dtype=float).ravel())
        return _split(f(*args), {**self.model.sizes, **TRAJECTORY})


def electric_energy(robot: Robot, motion: Motion, evaluator: Evaluator | None = None) -> float:
    """Electric energy of `motion` (J): ∫₀ᵀ Σ_i (k Γ_i² + Γ_i q̇_i) dt, Gauss–Legendre on each knot span, by
    the planner's model of it (a transfer: its double support's torques; `evaluator` must be that model's)."""
    from safemotion.model.double_support import model_for

    motion = motion.for_robot(robot)
    n_coefficients = motion.trajectory.coefficients.shape[1]
    model = (
        evaluator.model
        if evaluator is not None
        else model_for(robot, motion.support, n_coefficients, motion.task)
    )
    f = model.energy_function(n_coefficients, ends=motion.trajectory.ends)
    return float(f(motion.parameters))


def motion_evaluator(
    robot: Robot,
    support: str,
    task: dict | None = None,
    n_coefficients: int = 5,
    workspace: Workspace | None = None,
) -> Evaluator:
    """The planner's model of a motion: single support on `support`, or the double support its `task`
    describes (phase "double", its chain target); kept in `workspace`."""
    from safemotion.model.double_support import model_for

    task = task or {}
    double = task.get("phase") == "double"
    key = (
        ("evaluate.motion", support, tuple(task["chain_target"]), n_coefficients, tuple(task.get("ends", ())))
        if double
        else ("evaluate.motion", support)
    )
    build = (
        (lambda: Evaluator(model_for(robot, support, n_coefficients, task), native=False))
        if double
        else (lambda: Evaluator.build(robot, support))
    )
    return Workspace.of(robot, workspace).cached(key, build)


def motion_values(
    robot: Robot, motion: Motion, times, workspace: Workspace | None = None
) -> dict[str, np.ndarray]:
    """Every quantity of `motion` at `times` (s) by the planner's model of it (`Evaluator.at_times`):
    single support, or — phase "double" — the double support of its chain target, through one native
    function per support foot and spline size (`double_support_evaluator`); evaluators kept in
    `workspace`."""
    task, n_coefficients = motion.task or {}, motion.trajectory.coefficients.shape[1]
    if task.get("phase") == "double":
        ev = double_support_evaluator(
            robot, motion.support, n_coefficients, workspace, motion.trajectory.ends
        )
        return ev.at_times(motion, times, constants=task["chain_target"])
    return motion_evaluator(robot, motion.support, task, n_coefficients, workspace).at_times(motion, times)


def double_support_evaluator(
    robot: Robot,
    support: str,
    n_coefficients: int = 5,
    workspace: Workspace | None = None,
    ends: tuple[str, str] = AT_REST,
) -> Evaluator:
    """The double-support model moving the weight off `support` for any chain target: the target is the
    trajectory function's last input (`Evaluator.at_times(..., constants=task["chain_target"])`), so one
    native function per support foot and spline size serves every transfer; kept in `workspace`."""
    from safemotion.model.double_support import double_support_model

    def build() -> Evaluator:
        model = double_support_model(robot, support, np.zeros(12), n_coefficients, ends)  # target: an input
        return Evaluator(model, native=True, constants_input=True)

    key = ("evaluate.double_support_any_target", support, n_coefficients, tuple(ends))
    return Workspace.of(robot, workspace).cached(key, build)


def evaluate(
    robot: Robot, motion: Motion, times, evaluator: Evaluator | None = None
) -> dict[str, np.ndarray]:
    """Every model quantity of `motion` at `times` (s). Pass an `Evaluator` to reuse compiled code."""
    evaluator = evaluator or Evaluator.build(robot, motion.support)
    return evaluator.at_times(motion, times)


def inverse_dynamics(
    robot: Robot, support: str, q, dq, ddq, evaluator: Evaluator | None = None
) -> dict[str, np.ndarray]:
    """Single-support inverse dynamics: `tau` (n, 12) N·m, `wrench` (n, 6) ground on the support foot
    (force N, moment N·m, at the support sole origin, sole frame), `zmp` (n, 2) m in the sole frame."""
    evaluator = evaluator or Evaluator.build(robot, support, native=False)
    if evaluator.model.support != support:
        raise InvalidInput(f"evaluator is for the {evaluator.model.support} support, not {support!r}")
    out = evaluator.pointwise(q, dq, ddq)
    return {"tau": out["tau"], "wrench": out["wrench"], "zmp": out["zmp"]}
