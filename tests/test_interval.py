"""Interval arithmetic and the tape evaluator: soundness (sampled points inside every enclosure),
outward rounding against exact arithmetic, the thesis's worked example."""

import math
from fractions import Fraction

import casadi as ca
import mpmath
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from safemotion.errors import UnsupportedOperation
from safemotion.interval import arith as ia
from safemotion.interval.enclose import endpoint_upper, maximise, mean_value
from safemotion.interval.tape import IntervalTape

t = ca.SX.sym("t")
F1, F2 = 3 * t + 1, 2 * t - 2
F4 = ca.Function("f4", [t], [F1 - F2])
F4_RATE = ca.Function("f4_rate", [t], [F1 - F2, ca.jacobian(F1 - F2, t)])


def test_thesis_worked_example():
    tape = IntervalTape.of(F4)
    ((lo, hi),) = tape((np.array([0.0]), np.array([1.0])))
    assert lo[0, 0] == pytest.approx(1) and hi[0, 0] == pytest.approx(6)  # natural: [1, 6]
    ((lo, hi),) = tape((np.array([[0.0, 0.5]]), np.array([[0.5, 1.0]])))  # one bisection
    assert lo.min() == pytest.approx(2) and hi.max() == pytest.approx(5)  # [2, 5]
    rate = IntervalTape.of(F4_RATE)
    (_, _), (d_lo, d_hi) = rate((np.array([0.0]), np.array([1.0])))
    assert d_lo[0, 0] > 0  # derivative 1 > 0: monotone, Sup = f4(1), Inf = f4(0)
    (a_lo, a_hi), _ = rate(np.array([0.0]))
    (b_lo, b_hi), _ = rate(np.array([1.0]))
    assert a_lo[0, 0] == pytest.approx(3) and b_hi[0, 0] == pytest.approx(4)  # [3, 4]
    assert endpoint_upper(a_hi, b_hi, d_lo, d_hi, np.zeros(1), np.ones(1))[0, 0] == pytest.approx(4)
    # every enclosure contains the exact range [3, 4], rounding included
    assert a_lo[0, 0] <= 3 and b_hi[0, 0] >= 4


def exact(x):
    return Fraction(float(x))


def test_rounding_of_correctly_rounded_ops_contains_exact():
    lo, hi = ia.add(*ia.point([0.1]), *ia.point([0.2]))
    assert exact(lo[0]) <= Fraction(0.1) + Fraction(0.2) <= exact(hi[0])
    assert lo[0] < hi[0]
    lo, hi = ia.mul(*ia.point([0.1]), *ia.point([3.0]))
    assert exact(lo[0]) <= Fraction(0.1) * 3 <= exact(hi[0])
    lo, hi = ia.div(*ia.point([1.0]), *ia.point([3.0]))
    assert exact(lo[0]) <= Fraction(1, 3) <= exact(hi[0])
    lo, hi = ia.sqrt(*ia.point([2.0]))
    assert exact(lo[0]) ** 2 <= 2 <= exact(hi[0]) ** 2


@pytest.mark.parametrize(
    "name, x",
    [
        ("sin", 1e-300),
        ("sin", 1.0),
        ("cos", 1e-8),
        ("cos", 1.5707963267948966),
        ("exp", 0.1),
        ("log", 3.0),
        ("tan", 1.5),
        ("sin", 3.141592653589793),
    ],
)
def test_libm_enclosures_contain_exact(name, x):
    mpmath.mp.prec = 200
    lo, hi = getattr(ia, name)(*ia.point([x]))
    value = getattr(mpmath, name)(mpmath.mpf(x))
    assert mpmath.mpf(lo[0]) <= value <= mpmath.mpf(hi[0])


def test_division_by_interval_with_zero_is_entire():
    lo, hi = ia.div(*ia.point([1.0]), np.array([-1.0]), np.array([2.0]))
    assert lo[0] == -np.inf and hi[0] == np.inf
    lo, hi = ia.inv(np.array([0.0]), np.array([1.0]))
    assert lo[0] == -np.inf and hi[0] == np.inf


def test_periodic_extrema():
    lo, hi = ia.sin(np.array([1.0]), np.array([2.0]))  # holds π/2
    assert hi[0] == 1.0 and lo[0] <= math.sin(1.0)
    lo, hi = ia.cos(np.array([3.0]), np.array([3.3]))  # holds π
    assert lo[0] == -1.0
    lo, hi = ia.tan(np.array([1.5]), np.array([1.6]))  # holds the pole π/2
    assert lo[0] == -np.inf and hi[0] == np.inf


def test_unsupported_operation_refused():
    x = ca.SX.sym("x")
    with pytest.raises(UnsupportedOperation, match="ATAN2"):
        IntervalTape.of(ca.Function("f", [x], [ca.atan2(x, 1 + x**2)]))


def test_if_else_hulls_undecided_branches():
    x = ca.SX.sym("x")
    f = IntervalTape.of(ca.Function("f", [x], [ca.if_else(x < 0, -1 - x**2, 2 + x)]))
    ((lo, hi),) = f((np.array([[-1.0, 0.5, -0.5]]), np.array([[-0.5, 1.0, 0.5]])))
    assert lo[0, 0] <= -2 and hi[0, 0] >= -1.25 and hi[0, 0] < 0  # decided: true branch only
    assert lo[0, 1] >= 2.5 - 1e-12  # decided: false branch only
    assert lo[0, 2] <= -1.25 and hi[0, 2] >= 2.5  # undecided: both branches


# Random expressions over every supported operation, evaluated on random boxes; sampled points
# must fall inside the enclosure.
UNARY = [
    ca.sin,
    ca.cos,
    ca.exp,
    lambda a: ca.log(1 + a**2),
    ca.fabs,
    lambda a: a**2,
    lambda a: -a,
    lambda a: ca.sqrt(ca.fabs(a)),
    lambda a: a**3,
    lambda a: 2 * a,
    lambda a: ca.tan(a / 4),
    lambda a: 1 / (2 + a**2),
    lambda a: a**4,
    lambda a: ca.fabs(a) ** 1.5,
    lambda a: (1 + a**2) ** ca.fmin(a, 1.0),
    lambda a: a**-3,
]
BINARY = [
    lambda a, b: a + b,
    lambda a, b: a - b,
    lambda a, b: a * b,
    lambda a, b: a / (1.5 + b**2),
    ca.fmin,
    ca.fmax,
    lambda a, b: ca.if_else(a < b, a * b, a - b),
    lambda a, b: ca.if_else(a <= b, a, b),
    lambda a, b: ca.logic_and(a > 0, b > 0) * a,
    lambda a, b: ca.logic_or(a > 0, b > 0) + b,
    lambda a, b: (a == b) + a,
    lambda a, b: (a != b) * b,
    lambda a, b: ca.logic_not(a > b) * a,
]
X = ca.SX.sym("x", 2)


@st.composite
def expressions(draw, depth=4):
    leaves = [X[0], X[1], ca.SX(draw(st.floats(-3, 3)))]
    if depth == 0 or draw(st.integers(0, 3)) == 0:
        return leaves[draw(st.integers(0, 2))]
    if draw(st.booleans()):
        return UNARY[draw(st.integers(0, len(UNARY) - 1))](draw(expressions(depth - 1)))
    return BINARY[draw(st.integers(0, len(BINARY) - 1))](
        draw(expressions(depth - 1)), draw(expressions(depth - 1))
    )


boxes = st.tuples(st.sampled_from([1e-300, 1e-8, 0.01, 1.0, 5.0, 0.0]), st.floats(-4, 4), st.floats(-4, 4))


@given(expressions(), boxes, boxes)
@settings(max_examples=150, deadline=None)
def test_random_expressions_are_enclosed(expr, box0, box1):
    f = ca.Function("f", [X], [expr])
    tape = IntervalTape.of(f)
    lo = np.array([box0[1], box1[1]])
    hi = lo + np.array([box0[0], box1[0]])
    ((elo, ehi),) = tape((lo, hi))
    rng = np.random.default_rng(0)
    pts = rng.uniform(lo, hi, (10_000, 2)).T
    pts[:, :4] = np.array([[lo[0], hi[0], lo[0], hi[0]], [lo[1], hi[1], hi[1], lo[1]]])
    vals = np.array(f(pts)).ravel()
    finite = np.isfinite(vals)
    assert np.all(vals[finite] >= elo[0, 0]) and np.all(vals[finite] <= ehi[0, 0])


def test_mean_value_and_branch_and_bound_on_a_wiggle():
    g = ca.sin(5 * t) * t - 0.3 * t**2
    f = IntervalTape.of(ca.Function("g", [t], [g, ca.jacobian(g, t)]))

    def run(a, b, ctx, p, pctx):
        (gl, gh), (dl, dh) = f((np.concatenate([a, p])[None], np.concatenate([b, p])[None]))
        n = a.size
        return (gl[:, :n], gh[:, :n], dl[:, :n], dh[:, :n]), (gl[:, n:], gh[:, n:])

    edges = np.linspace(0, 3, 5)
    res = maximise(run, edges[:-1], edges[1:], np.zeros(4, int), np.array([0, 0, 1, 1]), 2, np.array([1e-9]))
    dense_t = np.linspace(0, 3, 200001)
    dense = np.sin(5 * dense_t) * dense_t - 0.3 * dense_t**2
    for grp, sel in ((0, dense_t <= 1.5), (1, dense_t >= 1.5)):
        true_max = dense[sel].max()
        assert res.lower[0, grp] <= true_max + 1e-9
        assert res.upper[0, grp] >= true_max and res.upper[0, grp] - true_max < 1e-8
        assert res.argmax_lo[0, grp] <= res.at[0, grp] + 1e-3
    (gm, _), (d_lo, d_hi) = f(np.array([1.0]))[0], f((np.array([0.9]), np.array([1.1])))[1]
    mv_lo, mv_hi = mean_value((gm, gm), (d_lo, d_hi), np.array([0.9]), np.array([1.1]))
    vals = (
        np.sin(5 * np.linspace(0.9, 1.1, 1001)) * np.linspace(0.9, 1.1, 1001)
        - 0.3 * np.linspace(0.9, 1.1, 1001) ** 2
    )
    assert mv_lo[0, 0] <= vals.min() and vals.max() <= mv_hi[0, 0]


def test_round_to_nearest_is_checked():
    ia.assert_round_to_nearest()


def test_endpoint_upper_bounds_its_formula_computed_exactly():
    """The endpoint mean-value bound, rounded up product by product, in NumPy and compiled
    (`interval.native`), against the same formula in exact rational arithmetic on 2,000 random cases of
    each sign pattern of [D̲, D̄]."""
    from fractions import Fraction as Q

    from safemotion.interval import native
    from safemotion.interval.enclose import endpoint_upper as numpy_endpoint_upper

    def endpoint_upper(*args):
        compiled = native.endpoint_upper(*(v[None, :] for v in args[:4]), *args[4:])
        reference = numpy_endpoint_upper(*args)
        assert compiled is not None and np.array_equal(compiled[0], reference)  # the same rounding
        return reference

    rng = np.random.default_rng(7)
    n = 2000
    a = rng.uniform(-2, 2, n)
    b = a + 10.0 ** rng.uniform(-9, 0, n)
    ga, gb = (
        rng.normal(size=n) * 10.0 ** rng.uniform(-6, 2, n),
        rng.normal(size=n) * 10.0 ** rng.uniform(-6, 2, n),
    )
    for d_lo, d_hi in (
        (-rng.uniform(0, 5, n), rng.uniform(0, 5, n)),
        (rng.uniform(0, 5, n), rng.uniform(5, 9, n)),
        (-rng.uniform(5, 9, n), -rng.uniform(0, 5, n)),
    ):
        got = endpoint_upper(ga, gb, d_lo, d_hi, a, b)
        for k in range(n):
            if d_hi[k] <= 0:
                exact = Q(ga[k])
            elif d_lo[k] >= 0:
                exact = Q(gb[k])
            else:
                D, d = Q(d_hi[k]), Q(d_lo[k])
                exact = (D * Q(gb[k]) - d * Q(ga[k]) - D * d * (Q(b[k]) - Q(a[k]))) / (D - d)
            assert Q(got[k]) >= exact, k
            assert float(Q(got[k]) - exact) <= 1e-14 * (1 + abs(float(exact))) + 1e-300, k


def _quadratic_sup_exact(A, B, C, w):
    """sup over s ∈ [0, w] of A + B s + C s²/2, in rationals."""
    candidates = [A, A + B * w + C * w * w / 2]
    if C < 0 and 0 < -B / C < w:
        candidates.append(A - B * B / (2 * C))
    return max(candidates)


def test_taylor_upper_bounds_its_formula_computed_exactly():
    """The Taylor form's bound (`enclose.taylor_upper`), in NumPy and compiled, against the supremum of each
    end's quadratic computed in exact rationals over the exact box, on 2,000 random cases of each sign pattern
    of the slopes and the curvature (vertex inside, before and beyond the box): never below it, and within
    rounding of it (from the end whose quadratic is lower)."""
    from fractions import Fraction as Q

    from safemotion.interval import native
    from safemotion.interval.enclose import taylor_upper

    rng = np.random.default_rng(11)
    n = 2000
    a = rng.uniform(-2, 2, n)
    b = a + 10.0 ** rng.uniform(-9, 0, n)
    ga, gb = (
        rng.normal(size=n) * 10.0 ** rng.uniform(-6, 2, n),
        rng.normal(size=n) * 10.0 ** rng.uniform(-6, 2, n),
    )
    for scale in (1e-3, 1.0, 1e3):
        da, db = rng.normal(size=n) * scale, rng.normal(size=n) * scale
        for c in (-rng.uniform(0, 9, n) * scale / (b - a), rng.uniform(0, 9, n) * scale, np.zeros(n)):
            got = taylor_upper(ga, da, gb, db, c, a, b)
            compiled = native.taylor_upper(*(v[None, :] for v in (ga, da, gb, db, c)), a, b)
            assert compiled is not None and np.array_equal(compiled[0], got)  # the same rounding
            for k in range(n):
                w = Q(b[k]) - Q(a[k])
                exact = min(
                    _quadratic_sup_exact(Q(ga[k]), Q(da[k]), Q(c[k]), w),
                    _quadratic_sup_exact(Q(gb[k]), -Q(db[k]), Q(c[k]), w),
                )
                assert Q(got[k]) >= exact, k
                size = (
                    abs(ga[k]) + abs(gb[k]) + (abs(da[k]) + abs(db[k])) * float(w) + abs(c[k]) * float(w) ** 2
                )
                assert float(Q(got[k]) - exact) <= 1e-13 * (1 + size), k
    g, d = np.array([0.0, np.nan, 0.0]), np.array([np.inf, 0.0, 0.0])
    inf = taylor_upper(g, d, g, -d, np.array([0.0, 0.0, -np.inf]), np.zeros(3), np.ones(3))
    assert np.all(inf == np.inf)  # no finite bound from non-finite enclosures


SMOOTH_UNARY = [ca.sin, ca.cos, ca.exp, ca.sqrt, lambda e: 1 / e, lambda e: e**3, ca.log]


@st.composite
def smooth_expressions(draw, depth=4):
    """Random expressions of t from C∞ operations (with domain boundaries: √, 1/·, log)."""
    if depth == 0 or draw(st.integers(0, 3)) == 0:
        return t if draw(st.booleans()) else ca.SX(draw(st.floats(-3, 3)))
    if draw(st.booleans()):
        return SMOOTH_UNARY[draw(st.integers(0, len(SMOOTH_UNARY) - 1))](draw(smooth_expressions(depth - 1)))
    op = draw(st.sampled_from(["+", "-", "*", "/"]))
    x, y = draw(smooth_expressions(depth - 1)), draw(smooth_expressions(depth - 1))
    return {"+": x + y, "-": x - y, "*": x * y, "/": x / y}[op]


@given(smooth_expressions(), st.floats(-4, 4), st.sampled_from([1e-6, 0.01, 0.5, 3.0]))
@settings(max_examples=150, deadline=None)
def test_branch_and_bound_with_the_taylor_form_bounds_dense_samples(g, start, width):
    """maximise with the Taylor form (g, g', g'' on boxes; g, g' at points) on random smooth expressions,
    singular points included: every upper bound lies above 20,001 sampled values of its group, and the
    first-order bound on the same boxes is never needed for that."""
    from safemotion.interval.tape import is_smooth

    rate = ca.densify(ca.jacobian(g, t))
    f = ca.Function("g", [t], [g, rate, ca.densify(ca.jacobian(rate, t))])
    assume(is_smooth(f))  # CasADi may simplify, e.g. √(t·t) to |t|
    tape = IntervalTape.of(f)

    def run(a, b, ctx, p, pctx):
        (gl, gh), (dl, dh), (cl, ch) = tape((a[None], b[None]))
        (pl, ph), (pdl, pdh), _ = tape((p[None], p[None]))
        return (gl, gh, dl, dh, cl, ch), (pl, ph, pdl, pdh)

    edges = np.linspace(start, start + width, 5)
    res = maximise(
        run,
        edges[:-1],
        edges[1:],
        np.zeros(4, int),
        np.array([0, 0, 1, 1]),
        2,
        np.array([1e-6]),
        max_rounds=12,
    )
    dense_t = np.linspace(start, start + width, 20001)
    with np.errstate(all="ignore"):
        dense = np.array(ca.Function("v", [t], [g])(dense_t[None, :])).ravel()
    for grp, sel in ((0, dense_t <= edges[2]), (1, dense_t >= edges[2])):
        values = dense[sel][np.isfinite(dense[sel])]
        if values.size:
            assert res.upper[0, grp] >= values.max(), (grp, res.upper[0, grp], values.max())


def test_only_smooth_tapes_get_the_taylor_form():
    from safemotion.interval.tape import is_smooth

    smooth = [ca.sin(t) * t, t**2, 1 / t, ca.sqrt(t), t**-3]
    kinked = [ca.fmax(t, 0), ca.fabs(t), ca.if_else(t > 0, t, 0), t**2.5, t**t]
    assert all(is_smooth(ca.Function("f", [t], [e])) for e in smooth)
    assert not any(is_smooth(ca.Function("f", [t], [e])) for e in kinked)
