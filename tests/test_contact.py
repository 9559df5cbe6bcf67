"""The contact wrench cone's closed form against an independent computation: an LP over corner forces."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import linprog

from safemotion.certify.constraints import Safety, cone_rows
from safemotion.errors import InvalidInput

SOLE = {"x": (-0.040, 0.068), "y": (-0.0415, 0.0315)}  # HOAP-3 right sole (m, sole frame)
MU = 0.5


def corners(sole, inset=0.0):
    (x0, x1), (y0, y1) = sole["x"], sole["y"]
    return np.array(
        [
            (x0 + inset, y0 + inset),
            (x0 + inset, y1 - inset),
            (x1 - inset, y0 + inset),
            (x1 - inset, y1 - inset),
        ]
    )


def generated_by_corners(wrench, sole, mu, inset=0.0) -> bool:
    """Is `wrench` (F, M at the sole frame origin) a sum of corner forces in the pyramid |f_t| ≤ μ/√2 f_z?
    Feasibility LP over 12 unknowns (scipy linprog, HiGHS)."""
    m = mu / math.sqrt(2)
    pts = corners(sole, inset)
    a_eq = np.zeros((6, 12))
    for i, (px, py) in enumerate(pts):
        f = slice(3 * i, 3 * i + 3)
        a_eq[0:3, f] = np.eye(3)
        # M = p × f with p = (px, py, 0): (py fz, −px fz, px fy − py fx)
        a_eq[3, 3 * i + 2] = py
        a_eq[4, 3 * i + 2] = -px
        a_eq[5, 3 * i + 1], a_eq[5, 3 * i] = px, -py
    a_ub = []
    for i in range(4):
        for axis in (0, 1):
            for sign in (1, -1):
                row = np.zeros(12)
                row[3 * i + axis], row[3 * i + 2] = sign, -m
                a_ub.append(row)
    res = linprog(
        np.zeros(12),
        A_ub=np.array(a_ub),
        b_ub=np.zeros(len(a_ub)),
        A_eq=a_eq,
        b_eq=wrench,
        bounds=[(None, None)] * 12,
        method="highs",
    )
    return res.status == 0


def random_wrenches(rng, n):
    """Wrenches around the cone's boundary: sums of random corner forces (inside), scaled and perturbed."""
    pts = corners(SOLE)
    f = rng.uniform(0, 1, size=(n, 4, 1)) * np.concatenate(
        [rng.uniform(-0.45, 0.45, size=(n, 4, 2)), np.ones((n, 4, 1))], axis=2
    )
    force = f.sum(axis=1)
    moment = np.stack(
        [
            np.sum(pts[:, 1] * f[:, :, 2], 1),
            -np.sum(pts[:, 0] * f[:, :, 2], 1),
            np.sum(pts[:, 0] * f[:, :, 1] - pts[:, 1] * f[:, :, 0], 1),
        ],
        axis=1,
    )
    w = np.concatenate([force, moment], axis=1) * rng.uniform(1, 20, size=(n, 1))
    w[:, [0, 1, 3, 4, 5]] *= rng.uniform(0.6, 1.8, size=(n, 5))  # push some outside
    return w


def test_cone_rows_match_the_corner_force_lp():
    rng = np.random.default_rng(1)
    w = random_wrenches(rng, 10_000)
    rows = np.stack([expr for expr, _, _ in cone_rows(w, SOLE, MU)], axis=1)
    closed = np.all(rows <= 0, axis=1)
    # Far from the boundary the two must agree; at it (|row| tiny) either answer is acceptable.
    decisive = np.min(np.abs(rows), axis=1) > 1e-9 * w[:, 2]
    lp = np.array([generated_by_corners(wi, SOLE, MU) for wi in w[decisive]])
    assert 0.2 < closed.mean() < 0.8  # the sample straddles the boundary
    assert np.array_equal(closed[decisive], lp)


def test_cone_with_inset_is_the_cone_of_the_smaller_sole():
    rng = np.random.default_rng(2)
    w = random_wrenches(rng, 2_000)
    inset = 0.005
    rows = np.stack([expr for expr, _, _ in cone_rows(w, SOLE, MU, inset)], axis=1)
    lp = np.array([generated_by_corners(wi, SOLE, MU, inset) for wi in w])
    decisive = np.min(np.abs(rows), axis=1) > 1e-9 * w[:, 2]
    assert np.array_equal(np.all(rows <= 0, axis=1)[decisive], lp[decisive])


def test_a_yaw_moment_at_a_corner_cop_is_outside():
    """The case the thesis's friction row misses: CoP in a sole corner, no tangential force, a yaw moment."""
    x1, y1 = SOLE["x"][1], SOLE["y"][1]
    fz = 20.0
    w = np.array([0, 0, fz, y1 * fz * 0.999, -x1 * fz * 0.999, 0.5])  # CoP at the toe-left corner
    assert any(expr > 0 for expr, _, _ in cone_rows(w, SOLE, MU))
    assert not generated_by_corners(w, SOLE, MU)
    w[5] = 0.0
    assert all(expr <= 1e-12 for expr, _, _ in cone_rows(w, SOLE, MU))


def test_safety_parse_and_errors():
    s = Safety.parse("tau=10%,dq=5%,cop=5mm,mu=90%")
    assert (s.tau, s.dq, s.cop_m, s.mu_scale) == (0.10, 0.05, 0.005, 0.9)
    assert Safety.from_dict(s.to_dict()) == s
    for bad in ("tau=120%", "torque=10%", "cop=-1mm", "mu=0"):
        with pytest.raises(InvalidInput):
            Safety.parse(bad)
    with pytest.raises(InvalidInput):
        cone_rows(np.zeros(6), SOLE, MU, inset=0.05)
