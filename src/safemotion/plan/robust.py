"""A motion certified for every robot within the model's uncertainty (certify.uncertainty), by the exchange
method with room for the uncertainty.

The exchange method plans the nominal robot; the room is a planning margin per row and instant, the
first-order change of each row over the parameter box, c·Σ_i |∂g/∂θ_i| r_i (θ the bodies' masses and CoMs,
r the box's radii), as the kick's boxes get room for their parameters. After each plan the motion is
certified for the whole box; while it is not, the factor c doubles (the interval slopes of the certificate
overestimate the point slopes the room is computed from). The friction range enters the task's safety
(its lowest μ), limits in ranges the safety's headroom.
"""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np

from safemotion.certify.binding import bind
from safemotion.certify.constraints import constraint_expressions
from safemotion.certify.uncertainty import Uncertainty, certify_uncertain
from safemotion.errors import InfeasibleTask, SafeMotionError
from safemotion.model.quantities import build_model
from safemotion.plan.exchange import exchange
from safemotion.plan.margins import DEFAULT_MARGIN, RowMargins
from safemotion.plan.problem import Problem
from safemotion.plan.result import PlanResult, Progress, quiet

INSTANTS = 241  # where the room is tabulated (fractions of T), interpolated linearly in between


def uncertainty_room(problem: Problem, uncertainty: Uncertainty):
    """A function X → (INSTANTS, rows) first-order change Σ_i |∂g/∂θ_i| r_i of every continuous row over the
    parameter box, at X, in fractions of each row's range (the θ-Jacobian is built once)."""
    task = problem.task
    model = build_model(problem.robot, task.support, uncertain=True)
    values = model.values()
    g, _ = constraint_expressions(model, values, task.continuous, task.safety)
    f = ca.Function(
        "dg_dtheta",
        [model.q, model.dq, model.ddq, model.window, model.theta],
        [ca.densify(ca.jacobian(g, model.theta))],
    ).map(INSTANTS)
    lo, hi = uncertainty.box(model)
    radius = (hi - lo) / 2
    tau = np.linspace(0.0, 1.0, INSTANTS)
    basis, ns = problem.basis, problem.basis.n_coefficients
    matrices = [basis.matrix(tau, d) for d in range(3)]
    window = model.window_values(basis, tau)

    def room(x: np.ndarray) -> np.ndarray:
        p, duration = x[:-1].reshape(-1, ns), x[-1]
        states = [p @ m.T / duration**d for d, m in enumerate(matrices)]
        jac = np.array(f(*states, window, np.zeros((radius.size, INSTANTS))))
        jac = jac.reshape(g.numel(), INSTANTS, radius.size)  # mapped: columns [J(τ_0) | J(τ_1) | …]
        return (np.abs(jac) @ radius).T / problem.scales[None, :]

    return room


def robust_exchange(
    problem: Problem,
    uncertainty: Uncertainty,
    n: int = 13,
    margin: float = DEFAULT_MARGIN,
    max_rounds: int = 5,
    progress: Progress = quiet,
) -> PlanResult:
    """The exchange method with room for `uncertainty` until the motion is certified for the whole box."""
    safety = uncertainty.safety(problem.task.safety, problem.robot)
    if safety != problem.task.safety:
        problem = Problem.build(problem.robot, replace(problem.task, safety=safety))
    result = exchange(problem, n, margin, progress=progress)
    room_at = uncertainty_room(problem, uncertainty)
    factor = 1.0
    for r in range(1, max_rounds + 1):
        room = np.minimum(factor * room_at(result.motion.parameters), 0.45 - margin)
        progress(
            f"robust round {r}: room ×{factor:g} for {uncertainty.to_dict()} "
            f"(up to {room.max() * 100:.2g} % of a range)"
        )
        try:
            result = exchange(
                problem,
                n,
                RowMargins(margin, np.linspace(0.0, 1.0, INSTANTS), room),
                x0=result.motion.parameters,
                progress=progress,
            )
        except InfeasibleTask as exc:
            raise InfeasibleTask(
                f"no motion of this task leaves room for the uncertainty "
                f"{uncertainty.to_dict()} (×{factor:g} of the first-order change): "
                f"{exc}"
            ) from exc
        cert, sensitivity = certify_uncertain(
            problem.robot, result.motion, uncertainty, problem.task.continuous, safety=problem.task.safety
        )
        progress(f"robust round {r}: cost {result.cost:.5g}, {cert.status} for every robot in the box")
        if cert.certified:
            task = {**result.motion.task, "uncertainty": uncertainty.to_dict()}
            motion = bind(problem.robot, result.motion.with_(task=task), cert)
            return replace(
                result,
                method="exchange (robust)",
                motion=motion,
                certificate=cert,
                rounds=result.rounds
                + [{"robust_round": r, "room_factor": factor, "sensitivity": sensitivity}],
            )
        factor *= 2
    raise SafeMotionError(
        f"no motion certified for every robot in {uncertainty.to_dict()} after "
        f"{max_rounds} robust rounds; the last one was not (try a smaller uncertainty or a "
        "slower task)"
    )
