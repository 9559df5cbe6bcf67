"""The four discretisations of the continuous constraints (docs/SPEC.md §4), one call each:

- `grid(problem, N)`: g(X, t_k) ≤ 0 at N instants (thesis §4.3.2); the result is then certified,
  which proves (or rules out) violations between the grid points;
- `guaranteed(problem, K)`: rigorous interval suprema of g over K intervals handed to the optimiser,
  with the gradient of g at the maximiser (thesis §4.5, eq. 4.21);
- `hybrid(problem, N)`: grid optimisation, interval verification, g(X, t_k) ≤ −v_k with
  v_k += max(Sup over [t_{k−1}, t_k], Sup over [t_k, t_{k+1}], 0), until certified (§4.7, eqs 4.22–4.23);
- `exchange(problem, N)` (ours): grid optimisation, interval verification, and every maximiser
  instant where a bound exceeds the limit or the margin is thinner than half the planning margin is
  added to the constraint instants (nothing is over-tightened); until certified.

Every method plans against limits shrunk by `margin` (a fraction of each constraint's range, or a
`margins.RowMargins` per row and instant) and certifies against the true limits (docs/DESIGN.md
decision 5). Each returns a `result.PlanResult`. `METHODS` is the one registry of them by name (what
`plan` and the CLI choose from).

The parts they share: `rows` (which constraint rows at which instants), `margins`, `solve` (one IPOPT
solve), `result` (rounds, the result and its record).
"""

from __future__ import annotations

from typing import Callable

from safemotion.errors import InvalidInput
from safemotion.plan.exchange import exchange
from safemotion.plan.grid import grid
from safemotion.plan.guaranteed import guaranteed
from safemotion.plan.hybrid import hybrid
from safemotion.plan.problem import Problem
from safemotion.plan.result import PlanResult, Progress, quiet

METHODS: dict[str, Callable[..., PlanResult]] = {  # in the thesis's order (as listed above)
    "grid": grid,
    "guaranteed": guaranteed,
    "hybrid": hybrid,
    "exchange": exchange,
}

__all__ = ["METHODS", "exchange", "grid", "guaranteed", "hybrid", "plan"]


def plan(problem: Problem, method: str = "exchange", progress: Progress = quiet, **options) -> PlanResult:
    """Plan `problem` with one of METHODS (options as in that method's function)."""
    if method not in METHODS:
        raise InvalidInput(f"unknown planning method {method!r}; expected one of {tuple(METHODS)}")
    return METHODS[method](problem, progress=progress, **options)
