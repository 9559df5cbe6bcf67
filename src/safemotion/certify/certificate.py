"""Certificate of a motion: rigorous upper bounds of every continuous constraint over every time interval.

The motion's B-spline is piecewise cubic on the knot spans; each span is analysed with its exact
polynomial pieces (fractions, enclosed in floating-point intervals), so no box ever straddles a knot.
A cover of [0, T] by K intervals groups the boxes; for every constraint g ≤ 0 and every interval the
certificate holds Sup g (rigorous upper bound), a rigorous lower bound (a point value) and the
sub-interval holding the maximum. certified ⟺ every upper bound ≤ 0; a lower bound > 0 proves a
violation; anything else is undecided.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from fractions import Fraction

import casadi as ca
import numpy as np

from safemotion.certify.constraints import (
    ALL_KINDS,
    KINDS,
    MAX_INTERVALS,
    ConstraintInfo,
    Safety,
    constraint_expressions,
)
from safemotion.errors import InvalidInput
from safemotion.interval.enclose import maximise
from safemotion.interval.tape import IntervalTape, is_smooth
from safemotion.model.double_support import model_for
from safemotion.model.quantities import SymbolicModel, build_model
from safemotion.robot.load import Robot
from safemotion.robot.workspace import Workspace
from safemotion.trajectory.bspline import AT_REST, SplineBasis, exact_span_polynomials
from safemotion.trajectory.motion import Motion
from safemotion.trajectory.spline import SplineMotion, round_down, round_up

DEFAULT_TIGHTNESS = 0.005  # bisect until upper − lower ≤ 0.5 % of each constraint's range
DEFAULT_PIECES = 16  # initial boxes per (span ∩ cover interval)


@dataclass
class Certificate:
    """Per constraint (rows) and cover interval (columns): bounds of Sup g, g ≤ 0 required."""

    constraints: list[str]
    kinds: list[str]
    scales: np.ndarray
    cover: np.ndarray  # (K+1,) s
    upper: np.ndarray  # (n, K)
    lower: np.ndarray
    at: np.ndarray  # (n, K) s, where the lower bound was evaluated
    argmax: np.ndarray  # (n, K, 2) s, the sub-interval with the largest upper bound
    converged: np.ndarray
    stats: dict = field(default_factory=dict)
    partition: tuple = field(default=(), repr=False, compare=False)  # the final boxes (not saved): `cover=`

    @property
    def certified(self) -> bool:
        return bool(np.all(self.upper <= 0))

    @property
    def violated(self) -> bool:
        """A violation is proven: some rigorous point value exceeds its limit."""
        return bool(np.any(self.lower > 0))

    @property
    def status(self) -> str:
        return "certified" if self.certified else ("violated" if self.violated else "undecided")

    def margins(self) -> np.ndarray:
        """Worst margin per constraint in % of its range (negative: the bound exceeds the limit)."""
        return -self.upper.max(axis=1) / self.scales * 100

    def worst(self) -> list[dict]:
        """One row per constraint: worst upper bound over the cover, its margin (%), where."""
        rows = []
        for i, name in enumerate(self.constraints):
            k = int(np.argmax(self.upper[i]))
            rows.append(
                {
                    "constraint": name,
                    "kind": self.kinds[i],
                    "upper": float(self.upper[i, k]),
                    "lower": float(self.lower[i].max()),
                    "margin_pct": float(-self.upper[i, k] / self.scales[i] * 100),
                    "interval": k,
                    "argmax": [float(v) for v in self.argmax[i, k]],
                }
            )
        return rows

    def violations(self, proven: bool = False) -> list[dict]:
        """Constraints whose bound exceeds the limit (or, with proven=True, whose point value does)."""
        return [r for r in self.worst() if (r["lower"] > 0 if proven else r["upper"] > 0)]

    def worst_violation(self) -> tuple[dict, float] | None:
        """The proven violation that exceeds its limit most as a share of its range: (row of `violations`,
        that share), or None when none is proven."""
        proven = self.violations(proven=True)
        if not proven:
            return None
        share = [r["lower"] / self.scales[self.constraints.index(r["constraint"])] for r in proven]
        k = int(np.argmax(share))
        return proven[k], float(share[k])

    def worst_violation_by_kind(self, proven: bool = True) -> dict[str, float]:
        """Largest violation in % of the constraint's range, per kind (proven by a point value)."""
        values = self.lower if proven else self.upper
        out = {}
        for kind in ALL_KINDS:
            rows = [i for i, k in enumerate(self.kinds) if k == kind]
            if rows:
                v = float(np.max(values[rows].max(axis=1) / self.scales[rows])) * 100
                if v > 0:
                    out[kind] = v
        return out

    def summary(self) -> "Certificate":
        """The same proof over one interval [0, T]: per constraint, the worst upper bound (still a
        rigorous bound over the whole motion), the best lower bound and where they were found."""
        rows = np.arange(len(self.constraints))
        k_up, k_lo = np.argmax(self.upper, axis=1), np.argmax(self.lower, axis=1)
        return Certificate(
            self.constraints,
            self.kinds,
            self.scales,
            self.cover[[0, -1]],
            self.upper[rows, k_up][:, None],
            self.lower[rows, k_lo][:, None],
            self.at[rows, k_lo][:, None],
            self.argmax[rows, k_up][:, None],
            np.all(self.converged, axis=1, keepdims=True),
            {**self.stats, "summary_of_intervals": int(self.upper.shape[1])},
        )

    def to_dict(self) -> dict:
        return {
            "certified": self.certified,
            "status": self.status,
            "cover": self.cover.tolist(),
            "constraints": [
                {
                    "name": n,
                    "kind": k,
                    "scale": float(s),
                    "upper": u.tolist(),
                    "lower": lo.tolist(),
                    "at": a.tolist(),
                    "argmax": am.tolist(),
                    "converged": c.tolist(),
                }
                for n, k, s, u, lo, a, am, c in zip(
                    self.constraints,
                    self.kinds,
                    self.scales,
                    self.upper,
                    self.lower,
                    self.at,
                    self.argmax,
                    self.converged,
                )
            ],
            "stats": self.stats,
        }

    @staticmethod
    def from_dict(d: dict) -> "Certificate":
        cs = d["constraints"]
        try:
            return Certificate(
                constraints=[c["name"] for c in cs],
                kinds=[c["kind"] for c in cs],
                scales=np.array([c["scale"] for c in cs], float),
                cover=np.array(d["cover"], float),
                upper=np.array([c["upper"] for c in cs], float),
                lower=np.array([c["lower"] for c in cs], float),
                at=np.array([c["at"] for c in cs], float),
                argmax=np.array([c["argmax"] for c in cs], float),
                converged=np.array([c["converged"] for c in cs], bool),
                stats=d.get("stats", {}),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise InvalidInput(f"malformed certificate: {type(exc).__name__}: {exc}") from None


def with_theta(model: SymbolicModel, x: np.ndarray, theta) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """The tape's shared input: `x` alone, or (x ‖ θ_lo, x ‖ θ_hi) for a model with uncertain parameters θ."""
    if model.theta is None:
        return x
    if theta is None:
        raise InvalidInput("an uncertain certifier needs the parameter box theta = (lo, hi)")
    lo, hi = (np.asarray(v, float) for v in theta)
    if lo.shape != (model.theta.numel(),) or hi.shape != lo.shape or np.any(lo > hi):
        raise InvalidInput(f"theta must be two arrays of {model.theta.numel()} entries with lo ≤ hi")
    return np.r_[x, lo], np.r_[x, hi]


def local_boxes(breakpoints: list[Fraction], cover: list[Fraction], pieces: int, normalise: bool):
    """Boxes of local time: `pieces` equal ones per (piece between breakpoints ∩ cover interval), as outward
    rounded offsets from the piece's start (divided by its length when `normalise`), with their piece
    (context) and cover interval (group). Breakpoints and cover are exact fractions."""
    lo, hi, ctx, grp = [], [], [], []
    for i in range(len(breakpoints) - 1):
        u0, u1 = breakpoints[i], breakpoints[i + 1]
        scale = (u1 - u0) if normalise else 1
        for j in range(len(cover) - 1):
            c0, c1 = max(u0, cover[j]), min(u1, cover[j + 1])
            if c1 <= c0:
                continue
            a, b = round_down((c0 - u0) / scale), round_up((c1 - u0) / scale)
            edges = np.linspace(a, b, pieces + 1)
            edges[0], edges[-1] = a, b
            lo.append(edges[:-1])
            hi.append(edges[1:])
            ctx.append(np.full(pieces, i))
            grp.append(np.full(pieces, j))
    lo, hi, ctx, grp = map(np.concatenate, (lo, hi, ctx, grp))
    return lo, hi, ctx.astype(int), grp.astype(int)


def curvature_tape(x: ca.SX, s: ca.SX, per_box: ca.SX, g: ca.SX, rate: ca.SX) -> IntervalTape | None:
    """The tape of (g, ∂g/∂s, ∂²g/∂s²) for `maximise`'s Taylor form, or None when g has an operation that is
    not C∞ (`interval.tape.NON_SMOOTH`: the Taylor form needs g C² in s on every box)."""
    rate = ca.densify(rate)  # one row per constraint, structural zeros included
    outputs = ca.cse(
        [g, rate, ca.densify(ca.jacobian(rate, s))]
    )  # shared subexpressions once: −22 % instructions
    f = ca.Function("constraints_rate_curvature", [x, s, per_box], outputs)
    return IntervalTape.of(f) if is_smooth(f) else None


def method(curvature: IntervalTape | None) -> str:
    """How a certificate's bounds were computed (its stats' "method")."""
    taylor = " + Taylor form (2nd order, Lagrange remainder)" if curvature is not None else ""
    return f"interval tape; endpoint mean-value + monotonicity{taylor} ∩ natural; branch and bound"


def box_evaluator(
    tape: IntervalTape,
    x,
    span_lo: np.ndarray,
    span_hi: np.ndarray,
    point_tape: IntervalTape | None = None,
    curvature: IntervalTape | None = None,
):
    """`maximise`'s evaluate on boxes of local time s, each with its context's inputs. With `curvature` (the
    tape of g, ∂g/∂s, ∂²g/∂s²) on the boxes and `tape` (g, ∂g/∂s) on the points: the Taylor form; otherwise
    `tape` on the boxes and `point_tape` (g alone: half the instructions; default `tape`) on the points."""

    def at(t_lo, t_hi, k):
        return x, (t_lo[None, :], t_hi[None, :]), (span_lo[k].T, span_hi[k].T)

    def run(a, b, ctx, points, pctx):
        if curvature is not None:
            (g_lo, g_hi), (d_lo, d_hi), (c_lo, c_hi) = curvature(*at(a, b, ctx))
            (p_lo, p_hi), (pd_lo, pd_hi) = tape(*at(points, points, pctx))
            return (g_lo, g_hi, d_lo, d_hi, c_lo, c_hi), (p_lo, p_hi, pd_lo, pd_hi)
        if point_tape is None:
            n = a.size
            (g_lo, g_hi), (d_lo, d_hi) = tape(
                *at(np.concatenate([a, points]), np.concatenate([b, points]), np.concatenate([ctx, pctx]))
            )
            return (g_lo[:, :n], g_hi[:, :n], d_lo[:, :n], d_hi[:, :n]), (g_lo[:, n:], g_hi[:, n:])
        (g_lo, g_hi), (d_lo, d_hi) = tape(*at(a, b, ctx))
        ((p_lo, p_hi),) = point_tape(*at(points, points, pctx))
        return (g_lo, g_hi, d_lo, d_hi), (p_lo, p_hi)

    return run


@dataclass
class Certifier:
    """Interval program of every constraint for one robot, support foot and Ns (build once, reuse)."""

    model: SymbolicModel
    n_coefficients: int
    infos: list[ConstraintInfo]
    tape: IntervalTape
    span_lo: np.ndarray  # (n_spans, 4·Ns) enclosure of the exact span polynomials
    span_hi: np.ndarray
    symbols: tuple = field(default=(), repr=False)  # (X, s, span, g): the SX graph behind the tape
    safety: Safety = Safety()
    point_tape: IntervalTape | None = None  # g alone, for point values (default: `tape`)
    curvature_tape: IntervalTape | None = (
        None  # (g, ∂g/∂s, ∂²g/∂s²) on boxes: the Taylor form (None: first order)
    )
    ends: tuple[str, str] = AT_REST  # the motions' ends, at rest or free (trajectory.bspline)

    @staticmethod
    def build(
        robot: Robot,
        support: str,
        n_coefficients: int,
        kinds=KINDS,
        model: SymbolicModel | None = None,
        rows=None,
        safety: Safety = Safety(),
        uncertain: bool = False,
        ends: tuple[str, str] = AT_REST,
    ) -> "Certifier":
        """`rows(model, values) → (g, infos)` replaces the constraints of `kinds` (to enclose other
        quantities, e.g. the ZMP itself for a plot); `safety` shrinks the limits. With `uncertain`, the
        bodies' masses and CoMs θ (`model.quantities.inertial_parameters`) follow X in the tape's first
        input, so that `certify(…, theta=(lo, hi))` holds for every robot of that box."""
        model = model or build_model(robot, support, uncertain=uncertain)
        basis = SplineBasis(n_coefficients, ends)
        n_x = len(robot.leg_joints) * n_coefficients + 1
        n_theta = 0 if model.theta is None else model.theta.numel()
        x = ca.SX.sym("X", n_x + n_theta)
        s = ca.SX.sym("s")
        span = ca.SX.sym("span", 4 * n_coefficients)
        values = model.span_expressions(basis, x[:n_x], s, span, x[n_x:] if n_theta else None)
        g, infos = (
            rows(model, values) if rows is not None else constraint_expressions(model, values, kinds, safety)
        )
        rate = ca.densify(ca.jacobian(g, s))  # one row per constraint
        f = ca.Function("constraints_and_rate", [x, s, span], [g, rate])
        exact = exact_span_polynomials(n_coefficients, basis.ends)
        lo = np.array([[round_down(v) for row in sp for v in row] for sp in exact])
        hi = np.array([[round_up(v) for row in sp for v in row] for sp in exact])
        return Certifier(
            model,
            n_coefficients,
            infos,
            IntervalTape.of(f),
            lo,
            hi,
            (x, s, span, g),
            safety,
            IntervalTape.of(ca.Function("constraints", [x, s, span], [g])),
            curvature_tape(x, s, span, g, rate),
            basis.ends,
        )

    def _evaluate(self, x: np.ndarray):
        return box_evaluator(self.tape, x, self.span_lo, self.span_hi, self.point_tape, self.curvature_tape)

    def certify(
        self,
        motion: Motion,
        intervals: int | None = None,
        tightness: float = DEFAULT_TIGHTNESS,
        pieces: int = DEFAULT_PIECES,
        decide: bool = True,
        verdict: bool = False,
        theta: tuple[np.ndarray, np.ndarray] | None = None,
        cover: tuple = (),
    ) -> Certificate:
        """Certificate of `motion` over a cover of [0, T] by `intervals` equal intervals (default: the
        knot spans). `decide=False` stops at `tightness` even when the sign of a bound is unsettled
        (the guaranteed planner's inner evaluations); `verdict=True` stops refining once one
        violation is proven (a fast verdict: every bound rigorous, the unrefined ones loose, other
        constraints possibly undecided). An uncertain
        certifier needs `theta` = (lo, hi), the box of inertial parameters to certify for. `cover`: the
        `partition` of a certificate of a nearby motion on the same cover (its final boxes), to begin the
        branch and bound from instead of the uniform pieces (any cover of the intervals is sound)."""
        motion = motion.for_robot(self.model.robot)
        if motion.trajectory.coefficients.shape[1] != self.n_coefficients:
            raise InvalidInput(
                f"motion has Ns = {motion.trajectory.coefficients.shape[1]}, certifier {self.n_coefficients}"
            )
        if motion.trajectory.ends != self.ends:
            raise InvalidInput(f"motion has ends {motion.trajectory.ends}, certifier {self.ends}")
        if motion.support != self.model.support:
            raise InvalidInput(
                f"motion stands on the {motion.support} foot, certifier on the {self.model.support}"
            )
        x = with_theta(self.model, motion.parameters, theta)
        return self._certify(
            x, motion.duration, intervals, tightness, pieces, decide, verdict=verdict, cover=cover
        )

    def certify_box(
        self,
        x_lo: np.ndarray,
        x_hi: np.ndarray,
        intervals: int | None = None,
        tightness: float = DEFAULT_TIGHTNESS,
        pieces: int = DEFAULT_PIECES,
        max_rounds: int = 12,
    ) -> Certificate:
        """One certificate for every motion with parameters X in the box [x_lo, x_hi] (same T): its
        upper bounds hold for all X in the box and all t; a lower bound > 0 means every X in the box
        violates. Time is bisected; the box is not (split it yourself for tighter bounds)."""
        x_lo, x_hi = np.asarray(x_lo, float), np.asarray(x_hi, float)
        n_x = len(self.model.robot.leg_joints) * self.n_coefficients + 1
        if x_lo.shape != (n_x,) or x_hi.shape != (n_x,) or not np.all(x_lo <= x_hi) or x_lo[-1] != x_hi[-1]:
            raise InvalidInput(
                f"a parameter box needs x_lo ≤ x_hi of length {n_x} and one duration T (last entry)"
            )
        if not (np.all(np.isfinite(x_lo)) and np.all(np.isfinite(x_hi))):
            raise InvalidInput("parameter box bounds must be finite")
        return self._certify((x_lo, x_hi), float(x_lo[-1]), intervals, tightness, pieces, True, max_rounds)

    def partition(self, k_cover: int, pieces: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Boxes of span-local time s: `pieces` equal ones per (knot span ∩ cover interval), outward
        rounded, with their span (context) and cover interval (group)."""
        if not isinstance(k_cover, (int, np.integer)) or not 1 <= k_cover <= MAX_INTERVALS:
            raise InvalidInput(f"intervals must be an integer in 1 … {MAX_INTERVALS}, got {k_cover!r}")
        if not isinstance(pieces, (int, np.integer)) or pieces < 1:
            raise InvalidInput(f"pieces must be an integer ≥ 1, got {pieces!r}")
        n_spans = SplineBasis(self.n_coefficients, self.ends).n_spans
        return local_boxes(
            [Fraction(k, n_spans) for k in range(n_spans + 1)],
            [Fraction(j, k_cover) for j in range(k_cover + 1)],
            pieces,
            normalise=False,
        )

    def _certify(
        self,
        x,
        duration: float,
        intervals,
        tightness,
        pieces,
        decide,
        max_rounds: int = 40,
        verdict: bool = False,
        cover: tuple = (),
    ) -> Certificate:
        start = time.perf_counter()
        n_spans = SplineBasis(self.n_coefficients, self.ends).n_spans
        k_cover = int(intervals or n_spans)
        if not (0 < tightness < 1):
            raise InvalidInput(f"tightness must be in (0, 1), got {tightness!r}")
        lo, hi, ctx, grp = cover or self.partition(k_cover, pieces)
        tol = tightness * np.array([c.scale for c in self.infos])
        res = maximise(
            self._evaluate(x),
            lo,
            hi,
            ctx,
            grp,
            k_cover,
            tol,
            decide=decide,
            max_rounds=max_rounds,
            verdict=verdict,
        )
        T = duration
        at = T * (res.at_context / n_spans + res.at)  # span-local s → seconds (reporting only)
        arg_lo = T * (res.argmax_context / n_spans + res.argmax_lo)
        arg_hi = T * (res.argmax_context / n_spans + res.argmax_hi)
        stats = {
            "seconds": time.perf_counter() - start,
            "boxes": res.boxes_evaluated,
            "points": res.points_evaluated,
            "rounds": res.rounds,
            "tightness": tightness,
            "safety": self.safety.to_dict(),
            "method": method(self.curvature_tape),
        }
        return Certificate(
            constraints=[c.name for c in self.infos],
            kinds=[c.kind for c in self.infos],
            scales=np.array([c.scale for c in self.infos]),
            cover=np.array([T * j / k_cover for j in range(k_cover + 1)]),
            upper=res.upper,
            lower=res.lower,
            at=at,
            argmax=np.stack([arg_lo, arg_hi], axis=-1),
            converged=res.converged,
            stats=stats,
            partition=res.leaves,
        )


def certify(
    robot: Robot,
    motion: Motion,
    constraints=KINDS,
    intervals: int | None = None,
    tightness: float = DEFAULT_TIGHTNESS,
    safety: Safety = Safety(),
    verdict: bool = False,
    workspace: Workspace | None = None,
) -> Certificate:
    """Certificate of the continuous constraints of `motion` — `constraints` is a subset of KINDS
    (default: q, dq, tau, the contact wrench cone, fz, collision; "zmp" and "friction" are the thesis's
    contact rows) plus task kinds ("ground") — against the limits shrunk by `safety`, over a cover of
    [0, T] by `intervals` equal intervals (default: the knot spans). The built `Certifier` is kept in
    `workspace` (pass one to certify many motions; see `robot.workspace`). A `SplineMotion` (any
    per-joint B-splines) goes to `certify_splines`."""
    if isinstance(motion, SplineMotion):
        return certify_splines(robot, motion, constraints, intervals, tightness, safety, verdict, workspace)
    unknown = set(constraints) - set(ALL_KINDS)
    if unknown:
        raise InvalidInput(f"unknown constraint kinds {sorted(unknown)}; expected a subset of {ALL_KINDS}")
    n_coefficients = motion.trajectory.coefficients.shape[1]
    task = motion.task or {}
    double = tuple(task["chain_target"]) if task.get("phase") == "double" else None
    key = (
        "certify.certifier",
        motion.support,
        n_coefficients,
        motion.trajectory.ends,
        double,
        tuple(constraints),
        repr(safety.to_dict()),
    )
    certifier = Workspace.of(robot, workspace).cached(
        key,
        lambda: Certifier.build(
            robot,
            motion.support,
            n_coefficients,
            tuple(constraints),
            model=model_for(robot, motion.support, n_coefficients, motion.task),
            safety=safety,
            ends=motion.trajectory.ends,
        ),
    )
    return certifier.certify(motion, intervals, tightness, verdict=verdict)


def in_robot_order(motion: SplineMotion, robot: Robot) -> SplineMotion:
    """`motion` itself when its joints are already the robot's leg joints in order (its exact pieces, once
    computed, are kept), else `motion.for_robot(robot)`."""
    return motion if tuple(motion.joints) == tuple(robot.leg_joints) else motion.for_robot(robot)


def piece_state(n: int, degree: int, s: ca.SX, piece: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """(q, q̇, q̈) on a spline piece at local time s ∈ [0, 1]: `piece` holds each of the n joints' degree + 1
    power coefficients (joint-major), then 1/h (s⁻¹); its entries past these are left to the caller."""
    width = degree + 1
    a = ca.reshape(piece[: n * width], width, n)  # column j = joint j's coefficients by power
    inv_h = piece[n * width]
    powers = [s**k for k in range(width)]
    q = ca.vertcat(*[sum(a[k, j] * powers[k] for k in range(width)) for j in range(n)])
    dq = ca.vertcat(*[sum(k * a[k, j] * powers[k - 1] for k in range(1, width)) for j in range(n)]) * inv_h
    ddq = (
        ca.vertcat(
            *[sum(k * (k - 1) * a[k, j] * powers[k - 2] for k in range(2, width)) + 0 * s for j in range(n)]
        )
        * inv_h**2
    )
    return q, dq, ddq


@dataclass
class SplineCertifier:
    """Interval program of every constraint for motions given as any per-joint B-splines (trajectory.spline):
    on each piece the state is q = Σ a_k s^k, q̇ = Σ k a_k s^(k−1)/h, q̈ = Σ k(k−1) a_k s^(k−2)/h², with the
    piece's coefficient enclosures and 1/h as the per-box input. Ground rows, when asked for, hold the
    swing sole at z ≥ −GROUND_TOLERANCE throughout (a general motion has no swing window)."""

    model: SymbolicModel
    degree: int
    infos: list[ConstraintInfo]
    tape: IntervalTape
    safety: Safety = Safety()
    symbols: tuple = field(default=(), repr=False)  # (X, s, piece, g): the SX graph behind the tape
    curvature_tape: IntervalTape | None = (
        None  # (g, ∂g/∂s, ∂²g/∂s²) on boxes: the Taylor form (None: first order)
    )

    @staticmethod
    def build(
        robot: Robot,
        support: str,
        degree: int,
        kinds=KINDS,
        safety: Safety = Safety(),
        model: SymbolicModel | None = None,
        uncertain: bool = False,
    ) -> "SplineCertifier":
        """With `uncertain`, the bodies' masses and CoMs θ follow a placeholder entry in the tape's first
        input (as `Certifier.build`), for `certify(…, theta=(lo, hi))`."""
        model = model or build_model(robot, support, uncertain=uncertain)
        n_theta = 0 if model.theta is None else model.theta.numel()
        x = ca.SX.sym("X", 1 + n_theta)  # X[0] unused: nothing else is shared by every box
        s = ca.SX.sym("s")
        piece = ca.SX.sym("piece", len(robot.leg_joints) * (degree + 1) + 1)
        q, dq, ddq = piece_state(len(robot.leg_joints), degree, s, piece)
        if model.window_input:
            raise InvalidInput(
                "a double-support motion is certified from its safemotion motion file (its load "
                "ramp K(τ) is part of the task), not from general splines"
            )
        values = model.values(q, dq, ddq, model.window_of(0), x[1:] if n_theta else None)
        g, infos = constraint_expressions(model, values, kinds, safety)
        rate = ca.densify(ca.jacobian(g, s))  # one row per constraint
        f = ca.Function("spline_constraints_and_rate", [x, s, piece], [g, rate])
        return SplineCertifier(
            model,
            degree,
            infos,
            IntervalTape.of(f),
            safety,
            (x, s, piece, g),
            curvature_tape(x, s, piece, g, rate),
        )

    def boxes(self, motion: SplineMotion, intervals: int | None, pieces: int):
        """(box lo, hi, piece, cover interval, per-piece input lo, hi, exact cover) for `motion`."""
        motion = in_robot_order(motion, self.model.robot)
        if motion.support != self.model.support:
            raise InvalidInput(
                f"motion stands on the {motion.support} foot, certifier on the {self.model.support}"
            )
        if motion.degree > self.degree:
            raise InvalidInput(f"motion has degree {motion.degree}, certifier {self.degree}")
        p_lo, p_hi = motion.piece_enclosures()
        n, width = len(motion.joints), self.degree + 1
        if motion.degree < self.degree:  # pad each joint's coefficients with zeros

            def pad(a):
                return np.concatenate(
                    [
                        np.pad(
                            a[:, :-1].reshape(len(a), n, -1), ((0, 0), (0, 0), (0, width - motion.degree - 1))
                        ).reshape(len(a), -1),
                        a[:, -1:],
                    ],
                    axis=1,
                )

            p_lo, p_hi = pad(p_lo), pad(p_hi)
        bp = motion.breakpoints
        T = bp[-1]
        if intervals is not None and (not isinstance(intervals, int) or not 1 <= intervals <= MAX_INTERVALS):
            raise InvalidInput(f"intervals must be an integer in 1 … {MAX_INTERVALS}, got {intervals!r}")
        exact_cover = [T * Fraction(j, intervals) for j in range(intervals + 1)] if intervals else bp
        return (*local_boxes(bp, exact_cover, pieces, normalise=True), p_lo, p_hi, exact_cover)

    def certify(
        self,
        motion: SplineMotion,
        intervals: int | None = None,
        tightness: float = DEFAULT_TIGHTNESS,
        pieces: int = DEFAULT_PIECES,
        verdict: bool = False,
        theta: tuple[np.ndarray, np.ndarray] | None = None,
        extra: np.ndarray | None = None,
    ) -> Certificate:
        """Certificate of the exact splines of `motion` over a cover of [0, T] by `intervals` equal intervals
        (default: the pieces between knots); an uncertain certifier needs the box `theta` = (lo, hi).
        `extra`: (pieces, m) numbers appended to each piece's input, taken as exact (`certify.double`)."""
        start = time.perf_counter()
        motion = in_robot_order(motion, self.model.robot)
        if not (0 < tightness < 1):
            raise InvalidInput(f"tightness must be in (0, 1), got {tightness!r}")
        lo, hi, ctx, grp, p_lo, p_hi, exact_cover = self.boxes(motion, intervals, pieces)
        if extra is not None:
            p_lo, p_hi = np.hstack([p_lo, extra]), np.hstack([p_hi, extra])
        bp = motion.breakpoints
        run = box_evaluator(
            self.tape, with_theta(self.model, np.zeros(1), theta), p_lo, p_hi, curvature=self.curvature_tape
        )
        k_cover = len(exact_cover) - 1
        tol = tightness * np.array([c.scale for c in self.infos])
        res = maximise(run, lo, hi, ctx, grp, k_cover, tol, decide=True, verdict=verdict)
        u0 = np.array([float(v) for v in bp[:-1]])
        h = np.array([float(bp[i + 1] - bp[i]) for i in range(len(bp) - 1)])
        seconds = lambda c, s: np.where(c >= 0, u0[np.maximum(c, 0)] + s * h[np.maximum(c, 0)], np.nan)  # noqa: E731
        stats = {
            "seconds": time.perf_counter() - start,
            "boxes": res.boxes_evaluated,
            "points": res.points_evaluated,
            "rounds": res.rounds,
            "tightness": tightness,
            "safety": self.safety.to_dict(),
            "pieces": len(bp) - 1,
            "degree": motion.degree,
            "method": "exact spline pieces (rational), " + method(self.curvature_tape),
        }
        return Certificate(
            constraints=[c.name for c in self.infos],
            kinds=[c.kind for c in self.infos],
            scales=np.array([c.scale for c in self.infos]),
            cover=np.array([float(v) for v in exact_cover]),
            upper=res.upper,
            lower=res.lower,
            at=seconds(res.at_context, res.at),
            argmax=np.stack(
                [seconds(res.argmax_context, res.argmax_lo), seconds(res.argmax_context, res.argmax_hi)],
                axis=-1,
            ),
            converged=res.converged,
            stats=stats,
        )


def certify_splines(
    robot: Robot,
    motion: SplineMotion,
    constraints=KINDS,
    intervals: int | None = None,
    tightness: float = DEFAULT_TIGHTNESS,
    safety: Safety = Safety(),
    verdict: bool = False,
    workspace: Workspace | None = None,
) -> Certificate:
    """Certificate of a motion given as any per-joint B-splines (see `SplineCertifier`), its certifier kept
    in `workspace`."""
    unknown = set(constraints) - set(ALL_KINDS)
    if unknown:
        raise InvalidInput(f"unknown constraint kinds {sorted(unknown)}; expected a subset of {ALL_KINDS}")
    key = (
        "certify.spline_certifier",
        motion.support,
        motion.degree,
        tuple(constraints),
        repr(safety.to_dict()),
    )
    certifier = Workspace.of(robot, workspace).cached(
        key, lambda: SplineCertifier.build(robot, motion.support, motion.degree, tuple(constraints), safety)
    )
    return certifier.certify(motion, intervals, tightness, verdict=verdict)
