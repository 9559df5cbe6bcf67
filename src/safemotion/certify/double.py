"""Double support of any planner's walk: both soles flat and fixed at their scheduled poses, the body moving,
the split of the ground wrench between the feet chosen by the verifier.

The planner's file gives joint splines, not forces. A double-support instant is safe when *some* split of
the total ground wrench puts each foot's wrench in its contact wrench cone with the torques within their
limits. The verifier proves that existence by exhibiting a split: the model of `model.double_support`
(each foot's CoP at the same offset from its sole's centre, loads and tangential forces in proportion K,
the free yaw moment shared alike) with a load fraction K(t) on the non-root foot that is a cubic on each
piece of the phase (between two knots; its 4 Bernstein coefficients in [0, 1], so K is too): first the
planner's own K when the walk gives one, else K linear on each piece, its value at each knot the projection
of the ZMP (computed there in floating point) onto the segment between the two soles' centres, clamped to
[0, 1] — the split that keeps both CoPs as central as the ZMP allows; on the pieces where that split fails,
other witnesses in turn (`split_search`: the ZMP projection's, K minimising the worst split-dependent row in
floating point, shifts, levels), each piece keeping the first that certifies it. Every piece is
certified for every instant with its K — numbers the proof takes as exact, so the bound holds whatever
rounding chose them; K need not be continuous (a split is chosen at each instant). Why not an LP per interval
box: a rigorous LP bound over a box of states needs the wrench enclosure's LP dual rounded outward and is
no simpler; the exhibited split is sound, fast (the same interval tape as a library transfer), and when
it fails the report says so without claiming that no split exists.

Rows, and what a proven excess means:
- K-independent (`NECESSARY_KINDS`: a point value over the limit proves a violation whatever the split):
  joint positions and speeds, F_z ≥ 0, the closed chain (the other sole within `CHAIN_POSITION_M` and
  `CHAIN_ROTATION_RAD` of its scheduled pose relative to the root sole), the ZMP inside the convex hull of
  the two soles (each shrunk by the CoP inset; "zmp_hull[i]", metres outside the i-th edge), and the total
  tangential force inside the friction cone of μ ("friction_total": a sum of forces in a convex cone is in
  it, so this is necessary).
- Split-dependent (torques, both feet's cones): a bound ≤ 0 certifies; an excess only says that the chosen
  split fails there — the phase is then undecided, never violated, on their account.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from safemotion.certify.certificate import (
    DEFAULT_TIGHTNESS,
    Certificate,
    SplineCertifier,
    curvature_tape,
    in_robot_order,
    piece_state,
)
from safemotion.certify.constraints import TRANSFER_KINDS, ConstraintInfo, Safety, constraint_expressions
from safemotion.interval.tape import IntervalTape
from safemotion.model.double_support import double_support_model
from safemotion.robot.load import Robot
from safemotion.robot.workspace import Workspace
from safemotion.trajectory.spline import SplineMotion

HULL_EDGES = 8  # the convex hull of two rectangles has at most 8 edges (fewer: the last one repeated)
# per piece: K's 4 cubic Bernstein coefficients, the other sole's pose, the hull's edges
EXTRA = 4 + 12 + 3 * HULL_EDGES
NECESSARY_KINDS = frozenset({"q", "dq", "fz", "chain", "zmp", "friction"})
# splits tried on the pieces the first fails on: K moved by these, then K constant at these
SPLIT_SHIFTS = (0.1, -0.1, 0.2, -0.2, 0.3, -0.3)
SPLIT_LEVELS = tuple(np.linspace(0.0, 1.0, 11))
IDENTITY_TARGET = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)


def hull_rows(model, values: dict, hull: ca.SX, safety: Safety) -> list:
    """The split-independent contact rows (module docstring): ZMP in the hull (m), total friction."""
    rows = []
    zmp = values["zmp"]
    for i in range(HULL_EDGES):
        n_x, n_y, b = hull[3 * i], hull[3 * i + 1], hull[3 * i + 2]
        rows.append((n_x * zmp[0] + n_y * zmp[1] - b, f"zmp_hull[{i}]", "zmp", 0.1))
    f = values["wrench"][:3]
    mu = safety.mu_scale * model.robot.mu
    weight = model.robot.mass * float(abs(model.tree.gravity[2]))
    rows.append((f[0] ** 2 + f[1] ** 2 - mu**2 * f[2] ** 2, "friction_total", "friction", (mu * weight) ** 2))
    return rows


def build_double_certifier(
    robot: Robot, departing: str, degree: int, safety: Safety, necessary: bool = False
) -> SplineCertifier:
    """The interval program of a double-support phase rooted at the `departing` sole (any of the two: K is
    the other foot's share), for joint splines of degree ≤ `degree`; per piece, the `EXTRA` numbers.
    `necessary`: the split-independent rows only."""
    model = double_support_model(robot, departing, IDENTITY_TARGET, 5)
    n = len(robot.leg_joints)
    x, s = ca.SX.sym("X", 1), ca.SX.sym("s")
    piece = ca.SX.sym("piece", n * (degree + 1) + 1 + EXTRA)
    q, dq, ddq = piece_state(n, degree, s, piece)
    base = n * (degree + 1) + 1
    b, r = piece[base : base + 4], 1 - s
    load = b[0] * r**3 + 3 * b[1] * s * r**2 + 3 * b[2] * s**2 * r + b[3] * s**3
    window = ca.vertcat(load, piece[base + 4 : base + 16])
    values = model.values(q, dq, ddq, window)
    kinds = tuple(k for k in TRANSFER_KINDS if k in NECESSARY_KINDS) if necessary else TRANSFER_KINDS
    g, infos = constraint_expressions(model, values, kinds, safety)
    extra = hull_rows(model, values, piece[base + 16 :], safety)
    g = ca.vertcat(g, *(r[0] for r in extra))
    infos = infos + [ConstraintInfo(name, kind, float(scale)) for _, name, kind, scale in extra]
    rate = ca.densify(ca.jacobian(g, s))
    f = ca.Function("double_spline_constraints_and_rate", [x, s, piece], [g, rate])
    return SplineCertifier(
        model,
        degree,
        infos,
        IntervalTape.of(f),
        safety,
        (x, s, piece, g),
        curvature_tape(x, s, piece, g, rate),
    )


def _turn(o, a, b) -> float:
    """The z of (a − o) × (b − o): > 0 for a left turn."""
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Vertices (counter-clockwise) of the convex hull of 2-D points (Andrew's monotone chain)."""
    pts = sorted(map(tuple, np.round(points, 15)))

    def half(seq):
        out = []
        for p in seq:
            while len(out) >= 2 and _turn(out[-2], out[-1], p) <= 0:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(reversed(pts))
    return np.array(lower[:-1] + upper[:-1])


def hull_edges(robot: Robot, root_pose: np.ndarray, other: str, other_pose: np.ndarray, inset: float):
    """(HULL_EDGES·3,) the half-planes n·p ≤ b (n a unit outward normal) of the convex hull of both soles'
    rectangles, each shrunk by `inset`, in the root sole's frame."""
    root = "left" if other == "right" else "right"
    rel = np.linalg.inv(root_pose) @ other_pose
    corners = []
    for foot, placement in ((root, np.eye(4)), (other, rel)):
        (x0, x1), (y0, y1) = robot.soles[foot]["x"], robot.soles[foot]["y"]
        for cx in (x0 + inset, x1 - inset):
            for cy in (y0 + inset, y1 - inset):
                corners.append((placement @ [cx, cy, 0, 1])[:2])
    v = convex_hull(np.array(corners))
    edges = []
    for i in range(len(v)):
        a, b = v[i], v[(i + 1) % len(v)]
        d = b - a
        n = np.array([d[1], -d[0]]) / np.hypot(*d)  # outward for a counter-clockwise hull
        edges.append([n[0], n[1], float(n @ a)])
    edges += [edges[-1]] * (HULL_EDGES - len(edges))
    return np.array(edges[:HULL_EDGES]).ravel()


def sole_centre(robot: Robot, foot: str) -> np.ndarray:
    sole = robot.soles[foot]
    return np.array([sum(sole["x"]) / 2, sum(sole["y"]) / 2, 0.0, 1.0])


def load_fractions(model, motion: SplineMotion, target: np.ndarray, c_root, c_other) -> np.ndarray:
    """K at every breakpoint of `motion`: the ZMP's projection onto the segment between the sole centres
    (root-sole frame, 2-D), clamped to [0, 1] (module docstring)."""
    t = np.array([float(b) for b in motion.breakpoints])
    q, dq, ddq = (motion.evaluate(t, d) for d in (0, 1, 2))
    window = np.tile(np.r_[0.5, target], (t.size, 1))
    f = model.pointwise.map(t.size)
    out = dict(zip(model.names, f(q.T, dq.T, ddq.T, window.T)))
    zmp = np.asarray(out["zmp"]).T  # (N, 2)
    d = c_other[:2] - c_root[:2]
    k = (zmp - c_root[:2]) @ d / (d @ d)
    return np.clip(np.nan_to_num(k, nan=0.5), 0.0, 1.0)


def linear_loads(k0: np.ndarray, k1: np.ndarray) -> np.ndarray:
    """(pieces, 4) cubic Bernstein coefficients of K linear from k0 to k1 on each piece."""
    k0, k1 = np.asarray(k0, float), np.asarray(k1, float)
    return np.stack([k0, (2 * k0 + k1) / 3, (k0 + 2 * k1) / 3, k1], axis=-1)


def bernstein_loads(values: np.ndarray) -> np.ndarray:
    """(pieces, 4) cubic Bernstein coefficients through K at s = 0, 1/3, 2/3, 1 of each piece (`values`
    (pieces, 4)), clipped to [0, 1] — within it, K is in [0, 1] over the piece (convex hull)."""
    s = np.array([0.0, 1 / 3, 2 / 3, 1.0])[:, None]
    basis = np.hstack([(1 - s) ** 3, 3 * s * (1 - s) ** 2, 3 * s**2 * (1 - s), s**3])
    return np.clip(np.linalg.solve(basis, np.asarray(values, float).T).T, 0.0, 1.0)


def certify_double(
    robot: Robot,
    motion: SplineMotion,
    poses: dict[str, np.ndarray],
    safety: Safety = Safety(),
    tightness: float = DEFAULT_TIGHTNESS,
    workspace: Workspace | None = None,
    full: bool = False,
    planner: np.ndarray | None = None,
) -> tuple[Certificate, np.ndarray, str]:
    """(certificate, K on each piece as cubic Bernstein coefficients (pieces, 4), whose split it is) of the
    double-support phase `motion` (rooted at its `support` sole) with both soles fixed at `poses` (foot →
    4×4 world ← sole). The split tried first: the `planner`'s own (its K on the non-root foot, as loads), else
    the ZMP projection's. Every row, stopping at the first proven excess (`full`: every sign settled); when
    that excess is only the split's, the split-independent rows alone, to find a proven violation if there is
    one (the phase's verdict, `double_status`), and failing that a better split (`split_search`)."""
    root = motion.support
    other = "left" if root == "right" else "right"
    ws = Workspace.of(robot, workspace)
    motion = in_robot_order(motion, robot)  # one instance for every pass: its exact pieces computed once

    def certifier(necessary: bool) -> SplineCertifier:
        key = ("certify.double_spline_certifier", root, motion.degree, repr(safety.to_dict()), necessary)
        return ws.cached(key, lambda: build_double_certifier(robot, root, motion.degree, safety, necessary))

    rel = np.linalg.inv(poses[root]) @ poses[other]
    target = np.r_[rel[:3, 3], rel[:3, :3].ravel()]
    ks = load_fractions(
        certifier(False).model, motion, target, sole_centre(robot, root), rel @ sole_centre(robot, other)
    )
    fixed = np.tile(
        np.r_[target, hull_edges(robot, poses[root], other, poses[other], safety.cop_m)], (len(ks) - 1, 1)
    )

    def run(loads: np.ndarray, necessary: bool, verdict: bool) -> Certificate:
        extra = np.hstack([loads, fixed])
        return certifier(necessary).certify(motion, None, tightness, verdict=verdict, extra=extra)

    projection = linear_loads(ks[:-1], ks[1:])
    loads = projection if planner is None else np.clip(np.asarray(planner, float), 0.0, 1.0)
    cert = run(loads, False, not full)
    if not cert.certified and double_status(cert) != "violated":
        necessary = run(loads, True, True)
        if necessary.violated:
            return _labelled(necessary), loads, _whose(loads, planner)
        witnesses = ([projection] if planner is not None else []) + optimised_loads(
            certifier(False), motion, fixed
        )
        loads = split_search(lambda trial: run(trial, False, False), loads, witnesses)
        cert = run(loads, False, not full)
    return _labelled(cert), loads, _whose(loads, planner)


def _whose(loads: np.ndarray, planner) -> str:
    if planner is None:
        return "verifier's"
    same = np.all(np.isclose(loads, np.clip(planner, 0.0, 1.0), rtol=0, atol=0), axis=1)
    return (
        "planner's"
        if same.all()
        else ("verifier's" if not same.any() else "planner's, the verifier's on some pieces")
    )


def _labelled(cert: Certificate) -> Certificate:
    cert.stats["method"] += "; double support, a split exhibited: K cubic on each piece"
    return cert


def optimised_loads(certifier: SplineCertifier, motion: SplineMotion, fixed: np.ndarray) -> list[np.ndarray]:
    """Two witnesses (pieces, 4) from the split-dependent rows in floating point at 8 instants of each piece
    and 21 values of K: per instant the K whose worst row (in % of its range) is least, fitted by a line
    on each piece; and per piece the one K whose worst row over the piece is least."""
    _, s, piece, g = certifier.symbols
    dependent = [i for i, c in enumerate(certifier.infos) if c.kind not in NECESSARY_KINDS]
    scales = np.array([certifier.infos[i].scale for i in dependent])
    f = ca.Function("split_rows", [s, piece], [g[dependent]])
    lo, hi = motion.piece_enclosures()
    coeffs = (lo + hi) / 2
    taus, levels = np.linspace(0.0, 1.0, 8), np.linspace(0.0, 1.0, 21)
    p, t, k = (a.ravel() for a in np.meshgrid(np.arange(len(coeffs)), taus, levels, indexing="ij"))
    inputs = np.hstack([coeffs[p], np.repeat(k[:, None], 4, axis=1), fixed[p]])
    rows = np.asarray(f.map(p.size)(t[None, :], inputs.T))
    worst = np.nan_to_num((rows / scales[:, None]).max(axis=0), nan=np.inf).reshape(len(coeffs), 8, 21)
    per_instant = levels[np.argmin(worst, axis=2)]  # (pieces, 8)
    line = np.linalg.lstsq(np.stack([1 - taus, taus], axis=1), per_instant.T, rcond=None)[0].T
    constant = levels[np.argmin(worst.max(axis=1), axis=1)]
    return [np.clip(linear_loads(line[:, 0], line[:, 1]), 0.0, 1.0), np.repeat(constant[:, None], 4, axis=1)]


def split_search(run, loads: np.ndarray, witnesses=()) -> np.ndarray:
    """Loads (pieces, 4: K's Bernstein coefficients) where each piece the split fails on takes, in turn, the
    `witnesses`' K, its own K moved by each of `SPLIT_SHIFTS`, then K held at each of `SPLIT_LEVELS` —
    keeping the first that certifies it (`run(loads)`: a certificate with every sign settled, one cover
    interval per piece). Any K ∈ [0, 1] per instant is a split, so this only looks for a better witness;
    the final certificate proves whatever it claims."""
    best = loads.copy()
    failing = np.any(run(best).upper > 0, axis=0)  # per piece (one cover interval each)
    candidates = [lambda k, w=w: w[failing] for w in witnesses]
    candidates += [lambda k, d=d: k + d for d in SPLIT_SHIFTS]
    candidates += [lambda k, c=c: np.full_like(k, c) for c in SPLIT_LEVELS]
    for move in candidates:
        if not failing.any():
            break
        trial = best.copy()
        trial[failing] = np.clip(move(loads[failing]), 0.0, 1.0)
        passed = failing & ~np.any(run(trial).upper > 0, axis=0)
        best[passed] = trial[passed]
        failing &= ~passed
    return best


def double_status(cert: Certificate) -> str:
    """certified (every bound ≤ 0), violated (a split-independent row proven over its limit), or undecided."""
    if cert.certified:
        return "certified"
    necessary = [i for i, k in enumerate(cert.kinds) if k in NECESSARY_KINDS]
    return "violated" if np.any(cert.lower[necessary] > 0) else "undecided"
