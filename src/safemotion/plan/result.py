"""What a plan returns: its rounds (one IPOPT solve each, then certified), the certified motion, the
record."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, fields
from typing import Callable

import numpy as np

from safemotion.certify.binding import bind
from safemotion.certify.certificate import Certificate
from safemotion.plan.margins import Margin
from safemotion.plan.nlp import NLPResult
from safemotion.plan.problem import Problem
from safemotion.plan.rows import Conditions
from safemotion.trajectory.motion import Motion

Progress = Callable[[str], None]


def quiet(_: str) -> None:
    """A `Progress` that reports nothing."""


@dataclass
class Round:
    """One IPOPT solve of a plan and the certificate of its optimum. `record()` is its entry in the
    motion's solver record and rounds.json: every field but `nlp`, those that are None left out; times in
    wall-clock s."""

    # the solve itself, to warm-start the next round: not serialised (metadata "recorded": False)
    nlp: NLPResult = field(repr=False, metadata={"recorded": False})
    iterations: int
    cost: float  # s or J
    status: str  # IPOPT's
    rows: int  # continuous rows handed to IPOPT
    solver_s: float
    evaluations_s: float  # of our functions and derivatives
    certification_s: float = 0.0
    certificate: str | None = None  # certified, violated, undecided
    worst_margin_pct: float | None = None
    instants: int | None = None  # grid and added instants
    note: str | None = None
    max_violation_pct: float | None = None  # hybrid: the largest growth of its tightenings v_k
    added: int | None = None  # exchange: constraint-instants added for the next round
    intervals: int | None = None  # guaranteed: K
    interval_analysis_s: float | None = None  # guaranteed: in the suprema's branch and bound

    @staticmethod
    def of(solved: NLPResult, cert: Certificate | None, **details) -> "Round":
        """The round of the solve `solved`, its optimum certified by `cert` (None: not certified)."""
        proven = (
            {}
            if cert is None
            else {
                "certification_s": cert.stats["seconds"],
                "certificate": cert.status,
                "worst_margin_pct": float(cert.margins().min()),
            }
        )
        return Round(
            solved,
            solved.iterations,
            solved.cost,
            solved.status,
            solved.rows,
            solved.seconds - solved.evaluation_seconds,
            solved.evaluation_seconds,
            **proven,
            **details,
        )

    def record(self) -> dict:
        """The JSON-ready entry (key order: the fields')."""
        return {
            f.name: getattr(self, f.name)
            for f in fields(self)
            if f.metadata.get("recorded", True) and getattr(self, f.name) is not None
        }


@dataclass
class PlanResult:
    """A planned motion, certified (or not) against the true limits, with the solver's record."""

    method: str
    motion: Motion  # with its certificate, cost and solver record
    certificate: Certificate
    cost: float
    iterations: int  # IPOPT iterations, all rounds
    n_constraints: int  # rows handed to the optimiser in the last round (conditions + continuous)
    seconds: dict[str, float]  # solver, evaluations, certification, total (wall, s)
    rounds: list[dict] = field(default_factory=list)  # `Round.record()` of each, as in rounds.json

    @property
    def certified(self) -> bool:
        return self.certificate.certified


def certify(problem: Problem, x: np.ndarray, intervals: int) -> Certificate:
    """The certificate of the motion X against the true limits, over `intervals` equal intervals of [0, T]."""
    motion = problem.motion(x)
    return problem.certifier.certify(motion, intervals=intervals, pieces=max(2, math.ceil(96 / intervals)))


def finish(
    problem: Problem,
    method: str,
    cert: Certificate,
    rounds: list[Round],
    start: float,
    n_continuous: int,
    margin: Margin,
    details: dict | None = None,
) -> PlanResult:
    """The result of a plan: the last round's optimum with its certificate `cert`, bound; `start`: the
    `time.perf_counter()` when the plan started; `n_continuous`: continuous rows in the last round (before
    `ipopt_rows`); `details`: the method's own entries of the solver record."""
    x = rounds[-1].nlp.x
    records = [r.record() for r in rounds]
    seconds = {
        "solver": sum(r.solver_s for r in rounds),
        "evaluations": sum(r.evaluations_s for r in rounds),
        "certification": sum(r.certification_s for r in rounds),
        "total": time.perf_counter() - start,
    }
    iterations = sum(r.iterations for r in rounds)
    n_constraints = n_continuous + Conditions(problem).size
    cost = problem.cost(x, False)[0]
    solver = {
        "method": method,
        "nlp": "IPOPT (CasADi nlpsol), exact gradients and Hessian",
        "iterations": iterations,
        "rounds": records,
        "cpu_s": seconds,
        "n_constraints": n_constraints,
        **(details or {}),
    }
    unit = "s" if problem.task.cost == "duration" else "J"
    fraction = margin if isinstance(margin, float) else margin.describe()
    motion = problem.motion(
        x,
        cost={"name": problem.task.cost, "value": cost, "unit": unit},
        margins={
            "fraction_of_range": fraction,
            "planned_against": "limits shrunk by the margin",
            "certified_against": "true limits",
        },
        solver=solver,
    )
    motion = bind(problem.robot, motion, cert)
    return PlanResult(method, motion, cert, cost, iterations, n_constraints, seconds, records)
