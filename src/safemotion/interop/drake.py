"""A Drake `BsplineTrajectory` of the joint angles (e.g. `KinematicTrajectoryOptimization`'s
`ReconstructTrajectory(result)`) and a contact schedule → a walk document (`safemotion.plan/1`).

Pass what the trajectory holds — `basis().knots()`, `basis().order()`, `control_points()` (a list of
(joints, 1) arrays), the joint names of its rows — so that this module needs no Drake. The B-spline is taken
exactly as Drake evaluates it: order 4 (cubic) only, restricted to each phase exactly (a cubic B-spline's
restriction to [a, b] is a cubic B-spline on its knots inside, `interop.splines.restriction`); another order
is refused rather than approximated. Schedule times are the trajectory's own (s).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import BSpline

from safemotion.errors import InvalidInput
from safemotion.interop.splines import phases_document, restriction


def drake_spline(knots, order: int, control_points) -> BSpline:
    """The scipy B-spline (degree order − 1) Drake's knots and control points describe; checked."""
    if order != 4:
        raise InvalidInput(f"a Drake B-spline of order {order!r}: only order 4 (cubic) is taken exactly")
    t = np.asarray(knots, float).ravel()
    c = np.stack([np.asarray(p, float).reshape(-1) for p in control_points])  # (n_control, joints)
    if t.size != len(c) + order:
        raise InvalidInput(
            f"{t.size} knots for {len(c)} control points of order {order}: expected {len(c) + order}"
        )
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(c))):
        raise InvalidInput("a knot or a control point is NaN or infinite")
    if np.any(np.diff(t) < 0):
        raise InvalidInput("the knots must not decrease")
    return BSpline(t, c, order - 1, extrapolate=False)


def from_drake(knots, order: int, control_points, joints: list[str], schedule: list[dict], robot) -> dict:
    """The walk document of the trajectory (module docstring) and `schedule` ([{"t0", "t1", "contacts"},
    …], in the trajectory's time) for `robot` (a bundled name or a description)."""
    spline = drake_spline(knots, order, control_points)
    if len(joints) != spline.c.shape[1]:
        raise InvalidInput(f"{len(joints)} joint names for a trajectory of {spline.c.shape[1]} rows")
    start, end = float(spline.t[order - 1]), float(spline.t[-order])
    for i, ph in enumerate(schedule):
        a, b = ph.get("t0"), ph.get("t1")
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in (a, b)):
            raise InvalidInput(f"schedule phase {i}: t0 and t1 must be numbers of seconds, got {a!r}, {b!r}")
        if not (start - 1e-9 <= a < b <= end + 1e-9):
            raise InvalidInput(
                f"schedule phase {i}: [{a}, {b}] s is not inside the trajectory's [{start}, {end}] s"
            )
    pieces = [restriction(spline, ph["t0"], ph["t1"]) for ph in schedule]
    source = {
        "planner": "drake",
        "trajectory": "BsplineTrajectory",
        "order": order,
        "knots": int(spline.t.size),
    }
    return phases_document(robot, list(joints), pieces, schedule, source)
