"""Joint samples and a contact schedule → the phases of a walk document.

Two ways, both the motion the samples describe (cubic interpolation, `scipy.interpolate.make_interp_spline`),
not a fit to any family:
- `whole_spline` + `restriction`: one C² cubic for the whole walk (not-a-knot ends, or given end
  velocities) cut at the phase boundaries — each phase's splines are its restriction to [t0, t1] (clamped
  knots at the ends, the walk's knots inside), so the joins are C² up to rounding (join 2);
- `phase_spline`: a C² cubic per phase through that phase's samples, not-a-knot ends or given velocities
  at both ends (q continues between phases; with the velocities, q̇ too where they agree).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import BSpline, make_interp_spline, make_lsq_spline

from safemotion.errors import InvalidInput
from safemotion.io import FORMATS


def whole_spline(t: np.ndarray, q: np.ndarray, v0=None, v1=None) -> BSpline:
    """The C² cubic through (t, q) (q: (N, joints)); with `v0`, `v1`: those end velocities."""
    t, q = np.asarray(t, float), np.asarray(q, float)
    if t.ndim != 1 or q.shape[:1] != t.shape or t.size < 4:
        raise InvalidInput(f"expected at least 4 samples of times (N,) and angles (N, joints), got {q.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))):
        bad = int(np.argwhere(~np.isfinite(q).all(axis=1) | ~np.isfinite(t))[0, 0])
        raise InvalidInput(f"sample {bad} (t = {t[bad]!r}) holds NaN or an infinite angle")
    if np.any(np.diff(t) <= 0):
        raise InvalidInput("sample times must increase")
    bc = None
    if v0 is not None and v1 is not None:
        bc = ([(1, np.asarray(v0, float))], [(1, np.asarray(v1, float))])
    return make_interp_spline(t, q, k=3, bc_type=bc)


def restriction(spline: BSpline, a: float, b: float) -> tuple[np.ndarray, np.ndarray]:
    """(knots in phase time [0, b − a], coefficients (n, joints)) of `spline` on [a, b]."""
    eps = 1e-9 * max(1.0, abs(b))  # a walk knot this close to a phase end is that end (rounding)
    inner = np.unique(spline.t[(spline.t > a + eps) & (spline.t < b - eps)])
    knots = np.r_[[a] * 4, inner, [b] * 4]
    cuts = np.r_[a, inner, b]
    samples = np.unique(np.concatenate([np.linspace(u, w, 6) for u, w in zip(cuts[:-1], cuts[1:])]))
    local = make_lsq_spline(samples, spline(samples), knots, k=3)
    return knots - a, local.c


def phase_spline(t: np.ndarray, q: np.ndarray, v0=None, v1=None) -> tuple[np.ndarray, np.ndarray]:
    """(knots in phase time, coefficients (n, joints)) of the C² cubic through one phase's samples (t, q)
    with velocities v0, v1 at its ends (None: not-a-knot ends)."""
    spline = whole_spline(t, q, v0, v1)
    return spline.t - t[0], spline.c


def phases_document(robot, joints, pieces: list, schedule: list[dict], source: dict, joins=None) -> dict:
    """A walk document: `schedule` = [{"t0", "t1", "contacts": {sole: {"x", "y", "yaw"}}}, …], `pieces` its
    phases' (knots, coefficients), `joins` each phase's join (default 2)."""
    phases = []
    for i, (ph, (knots, coefficients)) in enumerate(zip(schedule, pieces)):
        splines = [
            {"knots": knots.tolist(), "coefficients": coefficients[:, j].tolist(), "degree": 3}
            for j in range(len(joints))
        ]
        phase = {
            "t0": ph["t0"],
            "t1": ph["t0"] + float(knots[-1]),
            "contacts": ph["contacts"],
            "splines": splines,
        }
        if i:
            phase["join"] = 2 if joins is None else int(joins[i])
        phases.append(phase)
    for prev, cur in zip(phases, phases[1:]):  # consecutive phases meet exactly
        cur["t0"] = prev["t1"]
        cur["t1"] = cur["t0"] + float(cur["splines"][0]["knots"][-1])
    return {
        "format": FORMATS["plan"],
        "robot": robot,
        "joints": list(joints),
        "phases": phases,
        "source": source,
    }


def yaw_of(rotation) -> float:
    """The yaw (rad) of a row-major 3×3 rotation (its x axis projected on the floor)."""
    r = np.asarray(rotation, float).reshape(3, 3)
    return math.atan2(r[1, 0], r[0, 0])
