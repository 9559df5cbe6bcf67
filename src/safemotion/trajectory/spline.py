"""Any per-joint B-spline motion (any degree ≥ 1, any knot vector), as exact piecewise polynomials.

A motion file's portable `splines` field — per joint `{"knots", "coefficients", "degree"}` over t ∈ [0, T] s,
the arguments of `scipy.interpolate.BSpline` — is all another planner needs to write. Floats in a file are
exact binary fractions: they are read as such (`fractions.Fraction(float)`, no rounding), so the pieces
computed here are the exact polynomials of the spline in the file; only their final coefficients are
enclosed in floating-point intervals (rounded outward), which is what makes a certificate hold for that
exact spline.

Pieces: the union of every joint's distinct knots cuts [0, T] into intervals [u_i, u_{i+1}] on which every
joint is one polynomial; on piece i, q_j(t) = Σ_k a_ijk s^k with s = (t − u_i)/h_i ∈ [0, 1],
h_i = u_{i+1} − u_i.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from fractions import Fraction
from functools import cached_property

import numpy as np
from scipy.interpolate import BSpline

from safemotion.errors import InvalidInput

# knots per joint spline read from a file: exact pieces (fractions); measured: verify 3 s at 200,
# 21 s at 1000
MAX_KNOTS = 1000
MAX_DEGREE = 9  # polynomial degree of a joint spline read from a file


def _numbers(values, what: str) -> np.ndarray:
    """A flat list of finite JSON numbers (no strings, no bools) as a float array, else InvalidInput."""
    if not isinstance(values, (list, tuple)):
        raise InvalidInput(f"{what} must be a list of numbers, got {type(values).__name__} {values!r:.80}")
    for i, v in enumerate(values):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise InvalidInput(f"{what}[{i}] must be a finite number, got {v!r:.80}")
    return np.asarray(values, dtype=float)


def round_down(fr: Fraction) -> float:
    """The largest float ≤ fr."""
    f = float(fr)
    return float(np.nextafter(f, -np.inf)) if Fraction(f) > fr else f


def round_up(fr: Fraction) -> float:
    """The smallest float ≥ fr."""
    f = float(fr)
    return float(np.nextafter(f, np.inf)) if Fraction(f) < fr else f


def _de_boor(knots: list[Fraction], coeffs: list[Fraction], degree: int, span: int, t: Fraction) -> Fraction:
    """Exact value at t of the spline on knot span `span` (knots[span] ≤ t ≤ knots[span + 1])."""
    d = [coeffs[j + span - degree] for j in range(degree + 1)]
    for r in range(1, degree + 1):
        for j in range(degree, r - 1, -1):
            left, right = knots[j + span - degree], knots[j + 1 + span - r]
            alpha = (t - left) / (right - left)
            d[j] = (1 - alpha) * d[j - 1] + alpha * d[j]
    return d[degree]


def _power_coefficients(values: list[Fraction], nodes: list[Fraction]) -> list[Fraction]:
    """Exact coefficients (by power of s) of the polynomial through (nodes, values): Newton form expanded."""
    n = len(nodes)
    dd = list(values)
    for level in range(1, n):
        for i in range(n - 1, level - 1, -1):
            dd[i] = (dd[i] - dd[i - 1]) / (nodes[i] - nodes[i - level])
    poly = [Fraction(0)] * n
    for i in range(n - 1, -1, -1):  # Horner on the Newton basis: poly = poly·(s − x_i) + dd_i
        shifted = [Fraction(0)] + poly[:-1]
        poly = [shifted[k] - nodes[i] * poly[k] for k in range(n)]
        poly[0] += dd[i]
    return poly


def joint_order(joints, robot) -> list[int]:
    """Indices into `joints` of each of `robot.leg_joints` (docs/DESIGN.md decision 9: names, never
    positions); a name that is no leg joint of the robot, or a leg joint left out, is an error."""
    names = list(robot.leg_joints)
    unknown = [j for j in joints if j not in names]
    if unknown:
        raise InvalidInput(
            f"motion joint {unknown[0]!r} is not a leg joint of robot {robot.name!r} "
            f"(expected the names {names})"
        )
    missing = [j for j in names if j not in joints]
    if missing:
        raise InvalidInput(f"motion has no trajectory for leg joint(s) {missing} of robot {robot.name!r}")
    return [list(joints).index(j) for j in names]


@dataclass(frozen=True)
class JointSpline:
    """One joint's B-spline as read from a file (floats, t in s, q in rad)."""

    knots: np.ndarray
    coefficients: np.ndarray
    degree: int

    @staticmethod
    def parse(name: str, d) -> "JointSpline":
        if not isinstance(d, dict) or not {"knots", "coefficients", "degree"} <= set(d):
            raise InvalidInput(
                f"spline of joint {name!r} must be an object with knots, coefficients and degree"
            )
        degree = d["degree"]
        if not isinstance(degree, int) or isinstance(degree, bool) or not 1 <= degree <= MAX_DEGREE:
            raise InvalidInput(
                f"spline of joint {name!r}: degree must be an integer in [1, {MAX_DEGREE}] (q̇ must "
                f"exist), got {degree!r}"
            )
        if isinstance(d["knots"], list) and len(d["knots"]) > MAX_KNOTS:
            raise InvalidInput(
                f"spline of joint {name!r}: {len(d['knots'])} knots; at most {MAX_KNOTS} are supported"
            )
        knots = _numbers(d["knots"], f"spline of joint {name!r}: knots")
        coeffs = _numbers(d["coefficients"], f"spline of joint {name!r}: coefficients")
        if knots.ndim != 1 or coeffs.ndim != 1:
            raise InvalidInput(f"spline of joint {name!r}: knots and coefficients must be flat lists")
        if not (np.all(np.isfinite(knots)) and np.all(np.isfinite(coeffs))):
            raise InvalidInput(f"spline of joint {name!r}: knots and coefficients must be finite (no NaN)")
        if np.any(np.diff(knots) < 0):
            raise InvalidInput(f"spline of joint {name!r}: knots must be non-decreasing")
        if coeffs.size != knots.size - degree - 1 or coeffs.size < degree + 1:
            raise InvalidInput(
                f"spline of joint {name!r}: {knots.size} knots at degree {degree} need "
                f"{knots.size - degree - 1} ≥ {degree + 1} coefficients, got {coeffs.size}"
            )
        if not knots[degree] < knots[-degree - 1]:
            raise InvalidInput(f"spline of joint {name!r}: its base interval [t_k, t_(n)] is empty")
        return JointSpline(knots, coeffs, degree)

    @property
    def domain(self) -> tuple[float, float]:
        return float(self.knots[self.degree]), float(self.knots[-self.degree - 1])

    @cached_property
    def scipy(self) -> BSpline:
        return BSpline(self.knots, self.coefficients, self.degree)


@dataclass(frozen=True)
class SplineMotion:
    """Joint B-splines of the leg joints (by name) over t ∈ [0, duration] s, standing on `support`."""

    robot: object  # a bundled name or a robot description (as in the file)
    support: str
    joints: tuple[str, ...]
    splines: tuple[JointSpline, ...]
    duration: float
    task: dict | None = None

    @staticmethod
    def from_dict(d: dict) -> "SplineMotion":
        """From a motion file's portable fields: `joints`, `splines` (a list in `joints` order or a dict keyed
        by joint name), `support`, `robot`; `duration` optional (default: the splines' common end)."""
        if d.get("support") not in ("right", "left"):
            raise InvalidInput(f"motion file: support must be 'right' or 'left', got {d.get('support')!r}")
        field_ = d.get("splines")
        if isinstance(field_, dict):
            joints = tuple(field_)
            raw = [field_[j] for j in joints]
        elif isinstance(field_, list):
            names = d.get("joints") or ()
            if not isinstance(names, list) or not all(isinstance(j, str) for j in names):
                raise InvalidInput(f"motion file: 'joints' must be a list of joint names, got {names!r:.80}")
            joints = tuple(names)
            if len(joints) != len(field_):
                raise InvalidInput(f"motion file: {len(field_)} splines for {len(joints)} names in 'joints'")
            raw = field_
        else:
            raise InvalidInput(
                "motion file needs 'splines': a list (in 'joints' order) or an object keyed by joint name"
            )
        if len(set(joints)) != len(joints):
            raise InvalidInput("motion file names a joint more than once")
        splines = tuple(JointSpline.parse(j, s) for j, s in zip(joints, raw))
        domains = {s.domain for s in splines}
        starts, ends = {a for a, _ in domains}, {b for _, b in domains}
        if starts != {0.0} or len(ends) != 1:
            raise InvalidInput(
                f"every spline must cover the same t ∈ [0, T] s; got domains {sorted(domains)}"
            )
        end = ends.pop()
        duration = d.get("duration", end)
        if isinstance(duration, bool) or not isinstance(duration, (int, float)):
            raise InvalidInput(f"motion file: duration must be a number of seconds, got {duration!r:.80}")
        if not (math.isfinite(duration) and duration > 0) or abs(duration - end) > 1e-12 * max(1.0, end):
            raise InvalidInput(
                f"motion duration {d.get('duration')!r} s differs from the splines' end {end} s"
            )
        return SplineMotion(d.get("robot"), d["support"], joints, splines, end, d.get("task"))

    def for_robot(self, robot) -> "SplineMotion":
        """Joints in `robot.leg_joints` order, mapped by name; unknown or missing names are errors."""
        order = joint_order(self.joints, robot)
        names = list(robot.leg_joints)
        return replace(self, joints=tuple(names), splines=tuple(self.splines[i] for i in order))

    @property
    def degree(self) -> int:
        return max(s.degree for s in self.splines)

    @cached_property
    def breakpoints(self) -> list[Fraction]:
        """Distinct knots of every joint inside [0, T], exact, increasing."""
        t_end = Fraction(self.duration)
        values = {Fraction(float(k)) for s in self.splines for k in s.knots}
        return sorted(v for v in values if 0 <= v <= t_end)

    @cached_property
    def exact_pieces(self) -> list[list[list[Fraction]]]:
        """[piece][joint][power] exact coefficients of q in s ∈ [0, 1] (padded to the largest degree)."""
        bp = self.breakpoints
        deg = self.degree
        out = [[None] * len(self.splines) for _ in range(len(bp) - 1)]
        for j, s in enumerate(self.splines):
            knots = [Fraction(float(k)) for k in s.knots]
            coeffs = [Fraction(float(c)) for c in s.coefficients]
            for i in range(len(bp) - 1):
                u0, u1 = bp[i], bp[i + 1]
                span = max(k for k in range(s.degree, len(knots) - s.degree - 1) if knots[k] <= u0)
                nodes = [Fraction(m + 1, s.degree + 2) for m in range(s.degree + 1)]
                values = [_de_boor(knots, coeffs, s.degree, span, u0 + x * (u1 - u0)) for x in nodes]
                poly = _power_coefficients(values, nodes)
                out[i][j] = poly + [Fraction(0)] * (deg + 1 - len(poly))
        self._check_smooth(out)
        return out

    def _check_smooth(self, pieces) -> None:
        """q and q̇ continuous at every interior breakpoint (else q̈, hence the torque, is unbounded there)."""
        bp = self.breakpoints
        for i in range(1, len(bp) - 1):
            h0, h1 = bp[i] - bp[i - 1], bp[i + 1] - bp[i]
            for j, name in enumerate(self.joints):
                left, right = pieces[i - 1][j], pieces[i][j]
                q_left, q_right = sum(left), right[0]
                dq_left = sum(k * a for k, a in enumerate(left)) / h0
                dq_right = right[1] / h1
                if q_left != q_right or dq_left != dq_right:
                    what = "q" if q_left != q_right else "q̇"
                    raise InvalidInput(
                        f"joint {name!r}: {what} jumps at t = {float(bp[i]):.9g} s (a knot of too high "
                        f"multiplicity for its degree): the torque is unbounded there; a "
                        "certifiable motion is C¹"
                    )

    def piece_enclosures(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi), (n_pieces, n_joints·(degree+1) + 1): each piece's coefficients row-major by joint, then
        1/h_i — outward-rounded enclosures of the exact values (the certifier's per-piece input)."""
        bp = self.breakpoints
        lo, hi = [], []
        for i, piece in enumerate(self.exact_pieces):
            flat = [a for joint in piece for a in joint] + [1 / (bp[i + 1] - bp[i])]
            lo.append([round_down(a) for a in flat])
            hi.append([round_up(a) for a in flat])
        return np.array(lo), np.array(hi)

    def evaluate(self, t, derivative: int = 0) -> np.ndarray:
        """(len(t), joints) q (rad), q̇ (rad/s) or q̈ (rad/s²), floating point (scipy)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        return np.stack([s.scipy(t, nu=derivative) for s in self.splines], axis=1)
