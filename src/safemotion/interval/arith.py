"""Interval arithmetic on NumPy arrays, rounded outward so that results are rigorous in floating point.

An interval array is a pair (lo, hi) of float64 arrays of one shape. Every operation returns an
enclosure of {x ∘ y : x ∈ [lo_x, hi_x], y ∈ [lo_y, hi_y]}.

Rounding. IEEE 754 makes +, −, ×, ÷ and √ correctly rounded under round-to-nearest: the computed
bound is within half an ulp of the exact one, so one `nextafter` step outward encloses it
(`_out1`). NumPy's sin, cos, tan, exp, log and pow are not correctly rounded: measured here within
1.2 ulp, documented for SIMD builds up to 4 ulp, so their bounds are widened by 4 ulps of the result
(`_out4`); a value v computed with error ≤ 4 ulp(v) after those steps encloses the exact one. Negation,
fabs, fmin, fmax and comparisons are exact. All of this assumes round-to-nearest, which
`assert_round_to_nearest` checks at import (some interval packages switch the rounding mode on import;
safemotion imports none of them).
"""

from __future__ import annotations

import numpy as np

INF = np.inf
PI_LO = 3.141592653589793  # float(pi) < pi
PI_HI = float(np.nextafter(PI_LO, INF))  # > pi


def assert_round_to_nearest() -> None:
    one, tiny, half_tiny = np.array([1.0]), np.array([2.0**-53]), np.array([2.0**-54])
    if not ((one + tiny)[0] == 1.0 and (one - half_tiny)[0] == 1.0 and (-one - tiny)[0] == -1.0):
        raise RuntimeError(
            "the floating-point rounding mode is not round-to-nearest: interval bounds "
            "would not be rigorous (did a library change the FPU mode?)"
        )


assert_round_to_nearest()


_SIGN = np.array(63, dtype=np.int64)
_ONE = np.array(1, dtype=np.int64)
_BIT_STEPS_FROM = 800  # entries: below this, NumPy's nextafter (a libm call per entry) costs less


def _down(x, n=1):
    """x stepped n floats toward −∞: `np.nextafter(x, −∞)` n times, bit for bit."""
    for _ in range(n):
        x = _next_down(x) if _long_float_array(x) else np.nextafter(x, -INF)
    return x


def _up(x, n=1):
    """x stepped n floats toward +∞: `np.nextafter(x, +∞)` n times, bit for bit."""
    for _ in range(n):
        x = _next_up(x) if _long_float_array(x) else np.nextafter(x, INF)
    return x


def _long_float_array(x) -> bool:
    return isinstance(x, np.ndarray) and x.dtype == np.float64 and x.size >= _BIT_STEPS_FROM


# np.nextafter calls libm once per entry; on long arrays a few vector operations on the bit patterns are 2–3×
# faster and give the same bits. A float's successor is the next bit pattern above +0 and the previous one
# below −0, once −0 is made +0 (both step to the least subnormal); the predecessor of x is −(successor of
# −x). An array holding NaN or +∞ (successor +∞, not the next pattern) goes to nextafter.
def _next_up(x: np.ndarray) -> np.ndarray:
    y = np.add(x, 0.0)  # +0 for ±0
    return np.nextafter(x, INF) if _nan_or_inf_above(y) else _step_from_zero(y)


def _next_down(x: np.ndarray) -> np.ndarray:
    y = np.subtract(0.0, x)  # −x, +0 for ±0
    return np.nextafter(x, -INF) if _nan_or_inf_above(y) else np.negative(_step_from_zero(y), out=y)


def _nan_or_inf_above(y: np.ndarray) -> bool:
    top = np.maximum.reduce(y, axis=None)  # NaN if any entry is NaN
    return not top < INF


def _step_from_zero(y: np.ndarray) -> np.ndarray:
    """y (no NaN, no +∞, no −0) stepped one float up, in place."""
    bits = y.view(np.int64)
    bits += (bits >> _SIGN) | _ONE  # +1 where the sign bit is clear, −1 where it is set
    return y


def _out1(lo, hi):
    return _down(lo), _up(hi)


def _out4(lo, hi):
    return _down(lo, 4), _up(hi, 4)


def point(x):
    x = np.asarray(x, dtype=float)
    return x, x.copy()


# NaN (∞ − ∞, 0·∞, …) is left to propagate: comparisons treat it as undecided, and evaluators turn a
# NaN bound of an output into the entire line.
def add(al, ah, bl, bh):
    return _out1(al + bl, ah + bh)


def sub(al, ah, bl, bh):
    return _out1(al - bh, ah - bl)


def neg(al, ah):
    return -ah, -al


def mul(al, ah, bl, bh):
    p0, p1, p2, p3 = al * bl, al * bh, ah * bl, ah * bh
    products = (p0, p1, p2, p3)
    if not all(isinstance(p, np.ndarray) and p.shape == p0.shape for p in products):  # nothing to reuse
        return _out1(
            np.minimum(np.minimum(p0, p1), np.minimum(p2, p3)),
            np.maximum(np.maximum(p0, p1), np.maximum(p2, p3)),
        )
    lo = np.minimum(p0, p1)
    np.minimum(lo, np.minimum(p2, p3), out=lo)
    hi = np.maximum(p0, p1, out=p0)
    np.maximum(hi, np.maximum(p2, p3, out=p2), out=hi)
    return _out1(lo, hi)


def inv(al, ah):
    """1/[a]; the entire line when [a] contains 0."""
    has0 = (al <= 0) & (ah >= 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        lo, hi = 1.0 / ah, 1.0 / al
    lo, hi = _out1(lo, hi)
    return np.where(has0, -INF, lo), np.where(has0, INF, hi)


def div(al, ah, bl, bh):
    """[a]/[b]; the entire line when [b] contains 0 (sound, if loose)."""
    has0 = (bl <= 0) & (bh >= 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        q = (al / bl, al / bh, ah / bl, ah / bh)
    lo = np.minimum(np.minimum(q[0], q[1]), np.minimum(q[2], q[3]))
    hi = np.maximum(np.maximum(q[0], q[1]), np.maximum(q[2], q[3]))
    lo, hi = _out1(lo, hi)
    return np.where(has0, -INF, lo), np.where(has0, INF, hi)


def sq(al, ah):
    a2, b2 = al * al, ah * ah
    straddle = (al < 0) & (ah > 0)
    lo = np.where(straddle, 0.0, np.minimum(a2, b2))
    hi = np.maximum(a2, b2)
    lo, hi = _out1(lo, hi)
    return np.maximum(lo, 0.0), hi


def twice(al, ah):
    return al * 2.0, ah * 2.0  # exact (or overflow to ±inf, still an enclosure)


def sqrt(al, ah):
    """√ on [a] ∩ [0, ∞); an interval entirely below 0 is undefined: the entire line."""
    neg_only = ah < 0
    with np.errstate(invalid="ignore"):
        lo, hi = np.sqrt(np.maximum(al, 0.0)), np.sqrt(np.maximum(ah, 0.0))
    lo, hi = _out1(lo, hi)
    lo = np.maximum(lo, 0.0)
    return np.where(neg_only, -INF, lo), np.where(neg_only, INF, hi)


def exp(al, ah):
    with np.errstate(over="ignore"):
        lo, hi = _out4(np.exp(al), np.exp(ah))
    return np.maximum(lo, 0.0), hi


def log(al, ah):
    with np.errstate(divide="ignore", invalid="ignore"):
        lo, hi = _out4(np.log(np.maximum(al, 0.0)), np.log(np.maximum(ah, 0.0)))
    bad = ah < 0
    return np.where(bad | (al <= 0), -INF, lo), np.where(bad, INF, hi)


def fabs(al, ah):
    straddle = (al < 0) & (ah > 0)
    lo = np.where(straddle, 0.0, np.minimum(np.abs(al), np.abs(ah)))
    return lo, np.maximum(np.abs(al), np.abs(ah))


def fmin(al, ah, bl, bh):
    return np.minimum(al, bl), np.minimum(ah, bh)


def fmax(al, ah, bl, bh):
    return np.maximum(al, bl), np.maximum(ah, bh)


def _contains_phase(al, ah, phase):
    """Whether [a] may contain a point phase + 2kπ (k integer), decided conservatively."""
    two_pi = 2 * PI_LO
    # (x − phase)/2π computed with a relative error far below 1e-12; widen by that before rounding.
    lo = (al - phase) / two_pi
    hi = (ah - phase) / two_pi
    slack = 1e-12 * (1.0 + np.abs(lo) + np.abs(hi))
    return np.floor(hi + slack) >= np.ceil(lo - slack)


def _periodic(fun, al, ah, max_phase, min_phase):
    with np.errstate(invalid="ignore"):
        fa, fb = fun(al), fun(ah)
    lo, hi = _out4(np.minimum(fa, fb), np.maximum(fa, fb))
    wide = (
        ~np.isfinite(al)
        | ~np.isfinite(ah)
        | (ah - al >= 2 * PI_LO)
        | (np.abs(al) > 1e15)
        | (np.abs(ah) > 1e15)
    )
    hi = np.where(wide | _contains_phase(al, ah, max_phase), 1.0, np.minimum(hi, 1.0))
    lo = np.where(wide | _contains_phase(al, ah, min_phase), -1.0, np.maximum(lo, -1.0))
    return lo, hi


def sin(al, ah):
    return _periodic(np.sin, al, ah, PI_LO / 2, -PI_LO / 2)


def cos(al, ah):
    return _periodic(np.cos, al, ah, 0.0, PI_LO)


def tan(al, ah):
    """tan is increasing between its poles π/2 + kπ; an interval that may hold a pole gives the line."""
    with np.errstate(invalid="ignore"):
        lo, hi = _out4(np.tan(al), np.tan(ah))
    k_lo = (al - PI_LO / 2) / PI_LO
    k_hi = (ah - PI_LO / 2) / PI_LO
    slack = 1e-12 * (1.0 + np.abs(k_lo) + np.abs(k_hi))
    pole = (np.floor(k_hi + slack) >= np.ceil(k_lo - slack)) | (np.abs(al) > 1e15) | (np.abs(ah) > 1e15)
    pole |= ~np.isfinite(al) | ~np.isfinite(ah)
    return np.where(pole, -INF, lo), np.where(pole, INF, hi)


def constpow(al, ah, c: float):
    """[a]^c for a constant c: integers exactly by repeated squaring rules, others on [a] ∩ [0, ∞)."""
    if c == int(c) and abs(c) <= 64:
        n = int(c)
        if n == 0:
            return np.ones_like(al), np.ones_like(ah)
        if n == 1:
            return al.copy(), ah.copy()
        if n == 2:
            return sq(al, ah)
        if n < 0:
            return inv(*constpow(al, ah, -n))
        with np.errstate(over="ignore"):
            pa, pb = np.power(al, n), np.power(ah, n)
        if n % 2:  # odd: increasing
            return _out4(pa, pb)
        straddle = (al < 0) & (ah > 0)
        lo, hi = _out4(np.where(straddle, 0.0, np.minimum(pa, pb)), np.maximum(pa, pb))
        return np.maximum(lo, 0.0), hi
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        pa, pb = np.power(np.maximum(al, 0.0), c), np.power(np.maximum(ah, 0.0), c)
    lo, hi = _out4(np.minimum(pa, pb), np.maximum(pa, pb))
    bad = ah < 0
    return np.where(bad, -INF, np.maximum(lo, 0.0)), np.where(bad, INF, hi)


def pow_(al, ah, bl, bh):
    """[a]^[b] = exp([b]·log([a])) for [a] > 0; an integer point exponent goes through constpow."""
    if np.all(bl == bh) and np.all(bl == np.round(bl)) and np.unique(bl).size == 1:
        return constpow(al, ah, float(bl.flat[0]))
    return exp(*mul(bl, bh, *log(al, ah)))


# Booleans are intervals within [0, 1]: [1, 1] true, [0, 0] false, [0, 1] undecided. Every test is
# written so that a NaN operand gives "undecided".
def lt(al, ah, bl, bh):
    return (ah < bl).astype(float), (~(al >= bh)).astype(float)


def le(al, ah, bl, bh):
    return (ah <= bl).astype(float), (~(al > bh)).astype(float)


def eq(al, ah, bl, bh):
    certain = (al == ah) & (bl == bh) & (al == bl)
    possible = ~((al > bh) | (bl > ah))
    return certain.astype(float), possible.astype(float)


def ne(al, ah, bl, bh):
    lo, hi = eq(al, ah, bl, bh)
    return 1.0 - hi, 1.0 - lo


def _truth(al, ah):
    """(certainly nonzero, possibly nonzero) as floats."""
    may_be_zero = ~((al > 0) | (ah < 0))
    is_zero = (al == 0) & (ah == 0)
    return (~may_be_zero).astype(float), (~is_zero).astype(float)


def not_(al, ah):
    """Logical not of a value interval: true iff the value is 0."""
    certain, possible = _truth(al, ah)
    return 1.0 - possible, 1.0 - certain


def and_(al, ah, bl, bh):
    a, b = _truth(al, ah), _truth(bl, bh)
    return np.minimum(a[0], b[0]), np.minimum(a[1], b[1])


def or_(al, ah, bl, bh):
    a, b = _truth(al, ah), _truth(bl, bh)
    return np.maximum(a[0], b[0]), np.maximum(a[1], b[1])


def if_else_zero(cl, ch, xl, xh):
    """c ? x : 0 — both branches hulled when c is undecided."""
    certain, possible = _truth(cl, ch)
    lo = np.where(certain == 1, xl, np.where(possible == 1, np.minimum(xl, 0.0), 0.0))
    hi = np.where(certain == 1, xh, np.where(possible == 1, np.maximum(xh, 0.0), 0.0))
    return lo, hi


__all__ = [n for n in dir() if not n.startswith("_") and n not in ("math", "np", "annotations")]
