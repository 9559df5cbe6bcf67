"""Joint trajectories as cubic B-splines on uniform knots, each end at rest or free (docs/SPEC.md §1).

An end **at rest** (the thesis's motions, the default): three tied control points on clamped knots, so
q̇ = q̈ = 0 there for any coefficients. With Ns coefficients p_0..p_{Ns-1} per joint and both ends at rest,
the Ns+4 control points are (p_0, p_0, p_0, p_1, …, p_{Ns-2}, p_{Ns-1}, p_{Ns-1}, p_{Ns-1}) of a clamped
cubic B-spline with Ns uniform interior knots on τ = t/T ∈ [0, 1]; q(0) = p_0 and q(T) = p_{Ns-1}.

A **free** end (a motion that hands over its speed, issue 28): unclamped uniform knots continue past the
end (−3/m, −2/m, −1/m, 0 at the start), and its three control points are three free coefficients. There
q, q̇, q̈ = (c₀ + 4c₁ + c₂)/6, (c₂ − c₀)/(2h), (c₀ − 2c₁ + c₂)/h² depend only on those three control points
and the knot spacing h = T/m: two motions whose joining ends hold the same three control points (the same
doubles) and the same h join with the same q, q̇ and q̈ exactly, by construction. Control points per
joint: always m + 3 for m knot spans; a rest end ties three of them into one coefficient.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np
from scipy.interpolate import BSpline

from safemotion.errors import InvalidInput

DEGREE = 3
DEFAULT_COEFFICIENTS = 5  # Ns of the thesis's motions: 6 knot spans
MIN_COEFFICIENTS, MAX_COEFFICIENTS = 4, 20  # Ns per joint: the problem grows as Ns (its compile, its NLP)


MATRIX_MEMO = 256  # τ arrays whose basis matrices `SplineBasis.matrix` keeps
MATRIX_MEMO_SIZE = 1024  # … of at most this many instants

REST, FREE = "rest", "free"
AT_REST = (REST, REST)  # the thesis's motions: start and end at rest


def check_ends(ends) -> tuple[str, str]:
    """(start, end), each "rest" or "free"."""
    if not isinstance(ends, (tuple, list)) or len(ends) != 2 or any(e not in (REST, FREE) for e in ends):
        raise InvalidInput(f"ends must be two of {REST!r}, {FREE!r} (start, end), got {ends!r}")
    return (ends[0], ends[1])


@dataclass(frozen=True)
class SplineBasis:
    """The basis for `n_coefficients` (Ns ≥ 4) coefficients per joint, on normalised time τ ∈ [0, 1], each
    end at rest or free (module docstring)."""

    n_coefficients: int
    ends: tuple[str, str] = AT_REST

    def __post_init__(self):
        ns = self.n_coefficients
        if (
            isinstance(ns, bool)
            or not isinstance(ns, (int, np.integer))
            or not MIN_COEFFICIENTS <= ns <= MAX_COEFFICIENTS
        ):
            raise InvalidInput(
                f"Ns (coefficients per joint) must be an integer in [{MIN_COEFFICIENTS}, "
                f"{MAX_COEFFICIENTS}], got {ns!r}"
            )
        object.__setattr__(self, "ends", check_ends(self.ends))
        if self.n_spans < 2:
            raise InvalidInput(f"Ns = {ns} with ends {self.ends} leaves {self.n_spans} knot span; at least 2")

    @property
    def n_control(self) -> int:
        return self.n_spans + 3

    @cached_property
    def knots(self) -> np.ndarray:
        """Knot vector on τ (base interval [0, 1]), length n_control + 4: clamped at a rest end, uniform past
        a free one."""
        return self.knot_indices / self.n_spans

    @cached_property
    def knot_indices(self) -> np.ndarray:
        """The knots times m (integers j: knot j/m), as floats."""
        m = self.n_spans
        before = np.zeros(4) if self.ends[0] == REST else np.arange(-3, 1)
        after = np.full(4, m) if self.ends[1] == REST else np.arange(m, m + 4)
        return np.concatenate([before, np.arange(1, m), after]).astype(float)

    @cached_property
    def breakpoints(self) -> np.ndarray:
        """The distinct knots 0 = u_0 < … < u_Ns+1 = 1: the polynomial spans."""
        return self.knots[3:-3].copy()

    @property
    def n_spans(self) -> int:
        return self.n_coefficients - 3 + 2 * self.ends.count(REST)

    @cached_property
    def expansion(self) -> np.ndarray:
        """(n_control, Ns) matrix E: control points = E @ coefficients (a rest end: three tied rows)."""
        e = np.zeros((self.n_control, self.n_coefficients))
        rows = [[0, 1, 2]] if self.ends[0] == REST else [[0], [1], [2]]
        rows += [[i] for i in range(3, self.n_control - 3)]
        last = self.n_control - 3
        rows += [[last, last + 1, last + 2]] if self.ends[1] == REST else [[last], [last + 1], [last + 2]]
        for j, tied in enumerate(rows):
            e[tied, j] = 1
        return e

    @cached_property
    def _basis(self) -> BSpline:
        return BSpline(self.knots, np.eye(self.n_control), DEGREE, extrapolate=False)

    @cached_property
    def _derivatives(self) -> list[BSpline]:
        """The basis and its derivatives d = 1 … DEGREE (built once: planners ask thousands of times)."""
        return [self._basis] + [self._basis.derivative(d) for d in range(1, DEGREE + 1)]

    def matrix(self, tau: np.ndarray, derivative: int = 0) -> np.ndarray:
        """(len(tau), Ns) matrix M with q^(d)(τ) = M @ p (derivative d w.r.t. τ); read-only: the matrices
        of the last MATRIX_MEMO small τ arrays are kept (an optimiser asks for the same instants' at every
        iteration: 9,000 calls, 0.9 s of a G1 step's plan)."""
        tau = np.asarray(tau, dtype=float)
        key = (derivative, tau.shape, tau.tobytes()) if tau.size <= MATRIX_MEMO_SIZE else None
        memo = self._matrices
        if key is not None and key in memo:
            return memo[key]
        spline = self._derivatives[derivative] if derivative <= DEGREE else self._basis.derivative(derivative)
        values = spline(np.clip(tau, 0.0, 1.0))
        out = np.nan_to_num(values) @ self.expansion
        out.setflags(write=False)
        if key is not None:
            if len(memo) >= MATRIX_MEMO:
                memo.pop(next(iter(memo)))  # the oldest
            memo[key] = out
        return out

    @cached_property
    def _matrices(self) -> dict:
        """`matrix`'s memo: (derivative, shape, τ's bytes) → matrix, oldest first."""
        return {}

    @cached_property
    def span_polynomials(self) -> np.ndarray:
        """(n_spans, 4, Ns) array A: on span k, q(τ) = Σ_d (A[k, d] @ p) (τ − u_k)^d."""
        starts = self.breakpoints[:-1]  # Taylor expansion at the left end of each span (right limits)
        coeffs = np.stack(
            [
                self._basis.derivative(d)(starts) / math.factorial(d) if d else self._basis(starts)
                for d in range(4)
            ],
            axis=1,
        )  # (n_spans, 4, n_control)
        return coeffs @ self.expansion

    @cached_property
    def window_coefficients(self) -> np.ndarray:
        """(Ns,) coefficients (0, 1, …, 1, 0) of the swing window w(τ): 0 with zero slope at each end (a rest
        end: one coefficient 0; a free end: its three control points 0 — the sole is on the floor there,
        lifting off or touching down), rising to 1 in the middle spans (the narrowest such curve of this
        family; exact on its spans)."""
        w = np.ones(self.n_coefficients)
        w[: 1 if self.ends[0] == REST else 3] = 0.0
        w[self.n_coefficients - (1 if self.ends[1] == REST else 3) :] = 0.0
        return w

    def window(self, tau: np.ndarray) -> np.ndarray:
        """The swing window w(τ) ∈ [0, 1] at τ (see `window_coefficients`)."""
        return self.matrix(tau) @ self.window_coefficients

    def span_of(self, tau: np.ndarray) -> np.ndarray:
        """Index of the span holding each τ (the last span holds τ = 1)."""
        k = np.searchsorted(self.breakpoints, np.asarray(tau, dtype=float), side="right") - 1
        return np.clip(k, 0, self.n_spans - 1)


MAX_COEFFICIENTS = 20  # Ns: the exact span polynomials and the interval tapes grow with it
KNOT_BITS = 48  # T/(Ns+1) is kept to this many significant bits, so that every knot j·T/(Ns+1) is a double


def check_duration(duration: float) -> float:
    if isinstance(duration, bool) or not isinstance(duration, (int, float, np.floating, np.integer)):
        raise InvalidInput(f"duration T must be a number of seconds, got {duration!r}")
    d = float(duration)
    if not (math.isfinite(d) and d > 0):
        raise InvalidInput(f"duration T must be a positive finite number of seconds, got {duration!r}")
    return d


def representable_duration(duration: float, n_spans: int) -> float:
    """The duration nearest `duration` (within 2⁻⁴⁸ relative) whose knots j·T/n_spans, j = 0 … n_spans, are
    all exact doubles: T/n_spans is rounded to KNOT_BITS significant bits. The portable splines a motion
    file holds (knots as doubles) are then exactly the curve its parametrisation defines, and certifies."""
    if not 1 <= n_spans <= 2 ** (53 - KNOT_BITS):
        raise InvalidInput(f"{n_spans} knot spans: at most {2 ** (53 - KNOT_BITS)} are supported")
    step = duration / n_spans
    quantum = math.ldexp(1.0, math.frexp(step)[1] - KNOT_BITS)
    step = round(step / quantum) * quantum
    return step * n_spans


def check_coefficients(coefficients: np.ndarray, n_joints: int | None = None) -> np.ndarray:
    try:
        c = np.asarray(coefficients, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"coefficients must be a (joints, Ns) array of numbers (rad): {exc}") from None
    if c.ndim != 2:
        raise InvalidInput(f"coefficients must be a (joints, Ns) array, got shape {c.shape}")
    if n_joints is not None and c.shape[0] != n_joints:
        raise InvalidInput(f"coefficients must have one row per joint ({n_joints}), got {c.shape[0]}")
    if not np.all(np.isfinite(c)):
        bad = np.argwhere(~np.isfinite(c))[0]
        raise InvalidInput(
            f"coefficient [{bad[0]}, {bad[1]}] is {c[tuple(bad)]}; coefficients must be finite"
        )
    if c.shape[1] > MAX_COEFFICIENTS:
        raise InvalidInput(f"{c.shape[1]} coefficients per joint: at most {MAX_COEFFICIENTS} are supported")
    SplineBasis(c.shape[1])
    return c


@dataclass(frozen=True)
class JointTrajectory:
    """q(t) for every joint on t ∈ [0, duration]: coefficients (joints, Ns) in rad, duration in s."""

    coefficients: np.ndarray
    duration: float
    ends: tuple[str, str] = AT_REST  # each end at rest or free (module docstring)

    def __post_init__(self):
        object.__setattr__(self, "coefficients", check_coefficients(self.coefficients))
        object.__setattr__(self, "ends", check_ends(self.ends))
        n_spans = self.basis.n_spans
        object.__setattr__(self, "duration", representable_duration(check_duration(self.duration), n_spans))

    @property
    def basis(self) -> SplineBasis:
        return SplineBasis(self.coefficients.shape[1], self.ends)

    @property
    def knot_spacing(self) -> float:
        """h = T/m (s), an exact double (`representable_duration`)."""
        return self.duration / self.basis.n_spans

    def _times(self, t) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if not np.all(np.isfinite(t)):
            raise InvalidInput("times must be finite")
        end = self.duration * (1 + 2.0 ** (1 - KNOT_BITS))  # T as given, before `representable_duration`
        if np.any(t < 0) or np.any(t > end):
            raise InvalidInput(f"times must lie in [0, T = {self.duration}] s; got [{t.min()}, {t.max()}]")
        return np.minimum(t, self.duration)

    def evaluate(self, t, derivative: int = 0) -> np.ndarray:
        """(len(t), joints) array of q (rad), q̇ (rad/s) or q̈ (rad/s²) for derivative 0, 1, 2."""
        t = self._times(t)
        m = self.basis.matrix(t / self.duration, derivative)
        return m @ self.coefficients.T / self.duration**derivative

    def q(self, t) -> np.ndarray:
        return self.evaluate(t, 0)

    def dq(self, t) -> np.ndarray:
        return self.evaluate(t, 1)

    def ddq(self, t) -> np.ndarray:
        return self.evaluate(t, 2)

    @property
    def control_points(self) -> np.ndarray:
        """(joints, Ns+4) B-spline control points (rad)."""
        return self.coefficients @ self.basis.expansion.T

    def hull_bounds(self) -> dict[str, np.ndarray]:
        """Exact convex-hull bounds per knot span: q_min, q_max (rad), dq_min, dq_max (rad/s),
        (joints, spans).

        On span k the cubic uses control points k..k+3, its derivative (a quadratic spline) the
        derivative control points k..k+2; the curve lies in their convex hull.
        """
        c = self.control_points
        u = self.basis.knots
        d = 3 * np.diff(c, axis=1) / (u[4:-1] - u[1:-4]) / self.duration  # (joints, n_control - 1)
        n = self.basis.n_spans
        qk = np.stack([c[:, k : k + 4] for k in range(n)], axis=1)  # (joints, spans, 4) — span k = knot 3+k
        dk = np.stack([d[:, k : k + 3] for k in range(n)], axis=1)
        return {"q_min": qk.min(2), "q_max": qk.max(2), "dq_min": dk.min(2), "dq_max": dk.max(2)}

    def scipy_splines(self) -> list[BSpline]:
        """One `scipy.interpolate.BSpline` per joint over t ∈ [0, T] s that reproduces q(t) exactly: the knots
        j·T/(Ns+1) are exact doubles (`representable_duration`), the control points copies of coefficients."""
        step = self.knot_spacing  # exact: T was chosen so
        knots = self.basis.knot_indices * step  # j·h: exact doubles (j small, h of 48 bits)
        return [BSpline(knots, cp, DEGREE) for cp in self.control_points]

    def exact_end_state(self, side: str) -> list[tuple]:
        """Per joint, the exact (q, q̇, q̈) as fractions (rad, rad/s, rad/s²) at t = 0 (`side` "start") or
        t = T ("end"), from the exact pieces."""
        from fractions import Fraction

        if side not in ("start", "end"):
            raise InvalidInput(f"side must be 'start' or 'end', got {side!r}")
        breakpoints, pieces = self.exact_pieces()
        i = 0 if side == "start" else len(pieces) - 1
        h = breakpoints[i + 1] - breakpoints[i]  # piece i in s = (t − u_i)/h ∈ [0, 1]
        if side == "start":
            return [(a[0], a[1] / h, 2 * a[2] / h**2) for a in pieces[i]]
        zero = Fraction(0)
        return [
            (
                sum(a, zero),
                sum((k * c for k, c in enumerate(a)), zero) / h,
                sum((k * (k - 1) * c for k, c in enumerate(a)), zero) / h**2,
            )
            for a in pieces[i]
        ]

    def exact_pieces(self) -> tuple[list, list]:
        """(breakpoints, pieces) of the exact curve: breakpoints j·T/(Ns+1) as fractions, and per piece, per
        joint, the coefficients by power of s ∈ [0, 1] (s = (t − u_i)/h_i) — the form of
        `trajectory.spline.SplineMotion.exact_pieces`, to compare a file's splines with exactly."""
        from fractions import Fraction

        ns, m = self.coefficients.shape[1], self.basis.n_spans
        T = Fraction(self.duration)
        p = [[Fraction(float(v)) for v in row] for row in self.coefficients]
        pieces = []
        for span in exact_span_polynomials(ns, self.ends):  # [power][coefficient], of τ − u_k, τ ∈ [0, 1]
            scale = [Fraction(1, m) ** d for d in range(4)]
            pieces.append(
                [
                    [sum((a * c for a, c in zip(span[d], row)), Fraction(0)) * scale[d] for d in range(4)]
                    for row in p
                ]
            )
        return [T * Fraction(j, m) for j in range(m + 1)], pieces


@lru_cache(maxsize=None)
def exact_span_polynomials(n_coefficients: int, ends: tuple[str, str] = AT_REST) -> list:
    """The span polynomials of `SplineBasis(n, ends).span_polynomials` as exact fractions, from Cox–de Boor
    on the rational knots j/m: nested lists [span][power][coefficient] of `fractions.Fraction`.

    Certificates use these (enclosed in floating-point intervals), so that they hold for the exact
    B-spline, not for its rounded polynomial pieces."""
    from fractions import Fraction

    spline_basis = SplineBasis(n_coefficients, ends)
    ns, m, n_control = spline_basis.n_coefficients, spline_basis.n_spans, spline_basis.n_control
    knots = [Fraction(int(j), m) for j in spline_basis.knot_indices]

    def pmul(a, b):
        out = [Fraction(0)] * (len(a) + len(b) - 1)
        for i, x in enumerate(a):
            for j, y in enumerate(b):
                out[i + j] += x * y
        return out

    def padd(a, b):
        n = max(len(a), len(b))
        return [(a[i] if i < len(a) else 0) + (b[i] if i < len(b) else 0) for i in range(n)]

    spans = list(range(3, 3 + m))  # knot interval index of each span
    # basis[i][span] = polynomial in τ (coefficients by power), degree-0 first
    basis = [{k: ([Fraction(1)] if i == k else [Fraction(0)]) for k in spans} for i in range(len(knots) - 1)]
    for p in range(1, DEGREE + 1):
        new = []
        for i in range(len(knots) - 1 - p):
            poly = {}
            for k in spans:
                acc = [Fraction(0)]
                d1 = knots[i + p] - knots[i]
                if d1:
                    acc = padd(acc, pmul([-knots[i] / d1, 1 / d1], basis[i][k]))
                d2 = knots[i + p + 1] - knots[i + 1]
                if d2:
                    acc = padd(acc, pmul([knots[i + p + 1] / d2, -1 / d2], basis[i + 1][k]))
                poly[k] = acc
            new.append(poly)
        basis = new
    # Shift each span's polynomial to s = τ − u_k, then combine control points into coefficients.
    expansion = spline_basis.expansion
    result = []
    for k in spans:
        u = knots[k]
        shifted = []
        for i in range(n_control):
            c = basis[i][k] + [Fraction(0)] * (4 - len(basis[i][k]))
            # Taylor shift: coefficient of s^d = Σ_{e≥d} c_e C(e, d) u^(e−d)
            shifted.append(
                [sum(c[e] * math.comb(e, d) * u ** (e - d) for e in range(d, 4)) for d in range(4)]
            )
        rows = []
        for d in range(4):
            rows.append(
                [sum(shifted[i][d] * int(expansion[i, j]) for i in range(n_control)) for j in range(ns)]
            )
        result.append(rows)
    return result
