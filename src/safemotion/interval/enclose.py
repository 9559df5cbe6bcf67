"""Tight rigorous enclosures over boxes of one variable: mean-value forms, monotonicity, branch and bound.

For g on a box [a, b] with a derivative enclosure [D̲, D̄] ∋ g'(t), each endpoint gives a mean-value
bound: g(t) ≤ g(a) + D̄ (t − a) and g(t) ≤ g(b) − D̲ (b − t). Their minimum peaks where the two
lines cross, so Sup g ≤ (D̄ g(b) − D̲ g(a) − D̄ D̲ (b − a)) / (D̄ − D̲) when D̲ < 0 < D̄, and the
monotonicity test gives Sup g = g(b) (D̲ ≥ 0) or g(a) (D̄ ≤ 0) exactly. This bound is never worse
than the midpoint mean-value form `mean_value` and is intersected with the natural extension.
Near an interior maximum it overestimates by ≈ |g''| (b − a)²/8 even with the exact derivative range; where
g is C² on the box and an enclosure of g'' is given, Taylor's theorem with the Lagrange remainder from each
end (`taylor_upper`) is exact for a quadratic and overestimates by O((b − a)³): the demo step's
certificate then needs 5× fewer boxes.
Branch and bound (`maximise`) splits only the boxes whose upper bound could still exceed the best
lower bound (a rigorous point value) by more than the tolerance.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from safemotion.interval import arith as ia
from safemotion.interval import native


def mean_value(g_mid: tuple, d: tuple, a, b) -> tuple[np.ndarray, np.ndarray]:
    """Midpoint mean-value form g(m) + [D]·([a, b] − m), from an enclosure g_mid of g(m), m = (a+b)/2."""
    m = (a + b) / 2
    left = ia.sub(a, a, m, m)
    right = ia.sub(b, b, m, m)
    offset = (np.minimum(left[0], 0), np.maximum(right[1], 0))
    return ia.add(*g_mid, *ia.mul(*d, *offset))


def endpoint_upper(ga_hi, gb_hi, d_lo, d_hi, a, b) -> np.ndarray:
    """Rigorous upper bound of g on [a, b] from upper bounds of g(a), g(b) and [D̲, D̄] ∋ g' (see module).
    Where D̲ < 0 < D̄ every factor of the crossing's numerator D̄ g(b) + |D̲| g(a) + D̄ |D̲| (b − a) multiplies
    a positive number, so each product and sum is rounded up once and the quotient by D̄ − D̲ > 0 is
    rounded up from the denominator's side that makes it larger."""
    up, down = ia._up, ia._down
    with np.errstate(all="ignore"):  # lanes outside the crossing case are computed and discarded
        neg_lo = -d_lo
        w = up(b - a)
        num = up(up(up(d_hi * gb_hi) + up(neg_lo * ga_hi)) + up(up(d_hi * neg_lo) * w))
        den_lo, den_hi = down(d_hi - d_lo), up(d_hi - d_lo)
        crossing = up(num / np.where(num >= 0, den_lo, den_hi))
    out = np.where(d_hi <= 0, ga_hi, np.where(d_lo >= 0, gb_hi, crossing))
    return np.where(np.isnan(out), np.inf, out)


def _quadratic_sup(A, B, C, w):
    """Rigorous upper bound of sup_{s ∈ [0, w]} A + B s + C s²/2 (w ≥ 0; +inf unless A, B, C are finite).
    Convex (C ≥ 0): the larger end value; C < 0: A where B ≤ 0 (decreasing), the value at w where the vertex
    B/|C| is proven at or beyond w (increasing), otherwise the vertex value A + B²/(2|C|), an upper bound
    wherever the vertex lies. w² is rounded down where C < 0 (C w² then rounds up)."""
    up, down = ia._up, ia._down
    with np.errstate(all="ignore"):
        w2 = np.where(C < 0, down(w * w), up(w * w))
        at_w = up(up(A + up(B * w)) + up(0.5 * up(C * w2)))
        vertex = up(A + up(up(B * B) / down(-2.0 * C)))
        increasing = B >= up(-C * w)
        out = np.where(C >= 0, np.maximum(A, at_w), np.where(B <= 0, A, np.where(increasing, at_w, vertex)))
        ok = np.isfinite(A) & np.isfinite(B) & np.isfinite(C) & ~np.isnan(out)
    return np.where(ok, out, np.inf)


def taylor_upper(ga_hi, da_hi, gb_hi, db_lo, c_hi, a, b) -> np.ndarray:
    """Rigorous upper bound of g on [a, b] for g C² there, from g(a) ≤ ga_hi, g'(a) ≤ da_hi, g(b) ≤ gb_hi,
    g'(b) ≥ db_lo and g'' ≤ c_hi on [a, b]: by Taylor's theorem with the Lagrange remainder,
    g(a + s) ≤ ga_hi + da_hi s + c_hi s²/2 and g(b − s) ≤ gb_hi − db_lo s + c_hi s²/2 for s ∈ [0, b − a];
    the smaller of the two quadratics' maxima (over [0, w], w = b − a rounded up)."""
    w = ia._up(np.asarray(b, dtype=float) - a)
    return np.minimum(
        _quadratic_sup(ga_hi, da_hi, c_hi, w), _quadratic_sup(gb_hi, -np.asarray(db_lo), c_hi, w)
    )


def box_upper(box: tuple, pa: np.ndarray, pb: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The upper bound of g on each box [a, b]: the natural enclosure ∩ the endpoint mean-value form ∩, given
    an enclosure of g'' (box = (g_lo, g_hi, d_lo, d_hi, c_lo, c_hi)) and the endpoints' derivatives
    (pa, pb = (lo, hi, d_lo, d_hi) stacked), the Taylor form. Compiled where the interpreter is."""
    g_hi, d_lo, d_hi = box[1], box[2], box[3]
    if any(np.shape(v) != np.shape(g_hi) for v in (*box, *pa, *pb)):
        raise ValueError(
            f"enclosures of different shapes {[np.shape(v) for v in box]}, endpoints {pa.shape[1:]}: "
            "every output needs a row in each (densify structural zeros)"
        )
    first = native.endpoint_upper(pa[1], pb[1], d_lo, d_hi, a, b)
    ub = np.minimum(g_hi, first if first is not None else endpoint_upper(pa[1], pb[1], d_lo, d_hi, a, b))
    if len(box) == 6 and len(pa) == 4:
        second = native.taylor_upper(pa[1], pa[3], pb[1], pb[2], box[5], a, b)
        ub = np.minimum(
            ub, second if second is not None else taylor_upper(pa[1], pa[3], pb[1], pb[2], box[5], a, b)
        )
    return ub


@dataclass
class Maximum:
    """Certified bounds of Sup g_i over each group of boxes (arrays (n_outputs, n_groups))."""

    upper: np.ndarray  # rigorous upper bound of the supremum
    lower: np.ndarray  # rigorous lower bound: an outward-rounded point value
    at: np.ndarray  # where that point value was taken
    argmax_lo: np.ndarray  # the final box with the largest upper bound
    argmax_hi: np.ndarray
    at_context: np.ndarray  # the context (e.g. knot span) of `at` and of the argmax box
    argmax_context: np.ndarray
    converged: np.ndarray  # upper − lower ≤ tolerance
    boxes_evaluated: int
    points_evaluated: int
    rounds: int
    leaves: tuple = ()  # (lo, hi, context, group) of the final boxes: a cover to start a nearby problem from


Evaluate = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray], tuple]


def maximise(
    evaluate: Evaluate,
    lo: np.ndarray,
    hi: np.ndarray,
    context: np.ndarray,
    groups: np.ndarray,
    n_groups: int,
    tolerance: np.ndarray,
    *,
    decide: bool = False,
    max_rounds: int = 40,
    max_boxes: int = 200_000,
    min_width: float = 1e-13,
    verdict: bool = False,
) -> Maximum:
    """Branch and bound for Sup over each group of the boxes [lo, hi] (one variable) of every output.

    `evaluate(box_lo, box_hi, box_context, point_t, point_context)` returns (box, point): box = (g_lo, g_hi,
    d_lo, d_hi), natural enclosures of g and of its derivative over each box, and point = (p_lo, p_hi),
    enclosures of g at each point, arrays (n_outputs, ·); with (c_lo, c_hi) ∋ g'' over each box added to box
    and (pd_lo, pd_hi) ∋ g' at each point added to point (g C² on every box), the Taylor form tightens the
    bound (`box_upper`). `context` (an integer per box,
    e.g. the knot span) is passed through and inherited by the halves of a box. With `decide`, a box
    whose upper bound is > 0 is also split until the sign is settled (bound ≤ 0, or a point value > 0
    proves a violation in its group), so that constraints g ≤ 0 are certified or refuted, not undecided.
    With `verdict`, refinement stops altogether as soon as any point value proves a violation: the motion's
    verdict is then known; every bound stays rigorous, but those not yet refined may be loose (their
    `converged` is False). A bound within rounding
    of its point value (upper − lower ≤ 1e-12 of the tolerance scale: g constant, e.g. a joint resting exactly
    at its limit) is settled: bisection cannot decide its sign.
    """
    tol = np.asarray(tolerance, dtype=float)[:, None]
    best = _Bests.empty(tol.shape[0], n_groups)
    cols = np.arange(tol.shape[0])[:, None]

    # Endpoint values of the initial boxes; afterwards only midpoints are new.
    pending_points, pctx, inverse = _distinct_endpoints(lo, hi, context)
    a, b, ctx, grp = lo, hi, context, groups
    n_boxes_total, n_points_total, rounds = 0, 0, 0
    leaves = []
    pa = pb = None  # the boxes' endpoint enclosures, (2 or 4, n_outputs, n_boxes): lo, hi[, d_lo, d_hi]
    while a.size:
        rounds += 1
        box, point = evaluate(a, b, ctx, pending_points, pctx)
        point = np.stack(point)
        n_boxes_total += a.size
        n_points_total += pending_points.size
        pa, pb = _endpoint_enclosures(point, pa, pb, inverse, a.size)
        ub = box_upper(box, pa, pb, a, b)
        _fold_lower(best.lower, best.at, best.at_ctx, pa, pb, a, b, ctx, grp)
        proven = verdict and bool(np.any(best.lower > 0))
        settled = _settled(ub, best.lower[:, grp], tol, decide and not proven)
        done = np.all(settled, axis=0) | ((b - a) <= min_width)
        last = proven or rounds >= max_rounds or 2 * np.count_nonzero(~done) > max_boxes
        finish = np.ones_like(done) if last else done
        if np.any(finish):
            retired = (a[finish], b[finish], ctx[finish], grp[finish])  # (lo, hi, context, group)
            best.fold_upper(ub[:, finish], retired, cols)
            leaves.append(retired)
        keep = ~finish
        if not np.any(keep):
            break
        pa, pb = pa[:, :, keep], pb[:, :, keep]
        a, b, ctx, grp, pending_points, pctx = _halves(a[keep], b[keep], ctx[keep], grp[keep])
    cover = tuple(np.concatenate(parts) for parts in zip(*leaves)) if leaves else ()
    return best.maximum(tol, n_boxes_total, n_points_total, rounds, cover)


@dataclass
class _Bests:
    """The running bounds of `maximise`, arrays (n_outputs, n_groups): the best upper bound so far of the
    boxes retired and its box (`arg_lo`, `arg_hi`, `arg_ctx`), the best point lower bound so far and where
    (`at`, `at_ctx`) it was taken."""

    upper: np.ndarray
    lower: np.ndarray
    at: np.ndarray
    arg_lo: np.ndarray
    arg_hi: np.ndarray
    at_ctx: np.ndarray
    arg_ctx: np.ndarray

    @staticmethod
    def empty(n_out: int, n_groups: int) -> "_Bests":
        """No box seen: bounds −∞, places NaN, contexts −1."""
        upper = np.full((n_out, n_groups), -np.inf)
        lower = np.full((n_out, n_groups), -np.inf)
        at = np.full((n_out, n_groups), np.nan)
        arg_lo, arg_hi = np.full((n_out, n_groups), np.nan), np.full((n_out, n_groups), np.nan)
        at_ctx, arg_ctx = np.full((n_out, n_groups), -1), np.full((n_out, n_groups), -1)
        return _Bests(upper, lower, at, arg_lo, arg_hi, at_ctx, arg_ctx)

    def fold_upper(self, ub: np.ndarray, boxes: tuple, cols: np.ndarray) -> None:
        """Fold the upper bounds `ub` (n_outputs, n_boxes) of the retired `boxes` (lo, hi, context, group)
        into the best per group, remembering the argmax box (`_fold`)."""
        _fold(self.upper, self.arg_lo, self.arg_hi, self.arg_ctx, ub, *boxes, cols)

    def maximum(self, tol: np.ndarray, boxes: int, points: int, rounds: int, leaves: tuple) -> Maximum:
        """The result, `converged` where upper − lower ≤ tol (n_outputs, 1)."""
        return Maximum(
            upper=self.upper,
            lower=self.lower,
            at=self.at,
            argmax_lo=self.arg_lo,
            argmax_hi=self.arg_hi,
            at_context=self.at_ctx,
            argmax_context=self.arg_ctx,
            converged=self.upper - self.lower <= tol,
            boxes_evaluated=boxes,
            points_evaluated=points,
            rounds=rounds,
            leaves=leaves,
        )


def _endpoint_enclosures(
    point: np.ndarray, pa: np.ndarray | None, pb: np.ndarray | None, inverse: np.ndarray, n: int
) -> tuple[np.ndarray, np.ndarray]:
    """(pa, pb): the enclosures at the left and right ends of the n current boxes, (2 or 4, n_outputs, n),
    from the values at this round's points `point`: in the first round (pa None) the distinct endpoints,
    mapped back by `inverse`; afterwards the midpoints of the boxes split, each the right end of a left half
    and the left end of a right half."""
    if pa is None:
        point = point[:, :, inverse]
        return point[:, :, :n], point[:, :, n:]
    # children of split boxes: (left, right) pairs sharing the new midpoint
    return np.concatenate([pa, point], axis=2), np.concatenate([point, pb], axis=2)


def _settled(ub: np.ndarray, lower: np.ndarray, tol: np.ndarray, decide: bool) -> np.ndarray:
    """Which boxes' bounds `ub` (n_outputs, n_boxes) need no more splitting: within `tol` of their group's
    point lower bound `lower` (n_outputs, n_boxes); with `decide`, also only once the sign is settled (ub ≤ 0,
    or a point value > 0), or ub is within rounding (10⁻¹² tol) of the lower bound."""
    settled = ub <= lower + tol
    if decide:
        settled &= (ub <= 0) | (lower > 0) | (ub <= lower + 1e-12 * tol)
    return settled


def _distinct_endpoints(
    lo: np.ndarray, hi: np.ndarray, context: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(points, their contexts, inverse) of the initial boxes' endpoints: adjacent boxes share an endpoint,
    so each distinct (context, point) is evaluated once; `inverse` maps [lo, hi] concatenated to them."""
    keys = np.stack([np.concatenate([context, context]).astype(float), np.concatenate([lo, hi])], axis=1)
    ends, inverse = np.unique(keys, axis=0, return_inverse=True)
    return ends[:, 1], ends[:, 0].astype(int), inverse.ravel()


def _halves(a: np.ndarray, b: np.ndarray, ctx: np.ndarray, grp: np.ndarray) -> tuple[np.ndarray, ...]:
    """The boxes [a, b] bisected: (lo, hi, context, group) of the left halves then the right halves, and
    the new points, their midpoints, with their contexts."""
    mid = a + (b - a) / 2
    ctx2 = np.concatenate([ctx, ctx])
    return (
        np.concatenate([a, mid]),
        np.concatenate([mid, b]),
        ctx2,
        np.concatenate([grp, grp]),
        mid,
        ctx2[: mid.size],
    )


def _fold_lower(
    lower: np.ndarray,
    at: np.ndarray,
    at_ctx: np.ndarray,
    pa: np.ndarray,
    pb: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    ctx: np.ndarray,
    grp: np.ndarray,
) -> None:
    """lower[:, g] = max(lower[:, g], the best endpoint lower bound (pa, pb: (lo, hi, …) at a, b) of the
    boxes of group g), remembering where (`at`, `at_ctx`) it was taken."""
    n_out = lower.shape[0]
    lb_box = np.maximum(pa[0], pb[0])
    where = np.where(pa[0] >= pb[0], a, b)
    for g in np.unique(grp):
        sel = grp == g
        k = np.argmax(lb_box[:, sel], axis=1)
        best = lb_box[:, sel][np.arange(n_out), k]
        better = best > lower[:, g]
        lower[better, g] = best[better]
        at[better, g] = where[:, sel][np.arange(n_out), k][better]
        at_ctx[better, g] = ctx[sel][k][better]


def _fold(upper, arg_lo, arg_hi, arg_ctx, ub, a, b, ctx, grp, cols):
    """upper[:, g] = max(upper[:, g], ub of the boxes of group g), remembering the argmax box."""
    for g in np.unique(grp):
        sel = grp == g
        k = np.argmax(ub[:, sel], axis=1)
        best = ub[:, sel][cols[:, 0], k]
        better = best > upper[:, g]
        upper[better, g] = best[better]
        arg_lo[better, g] = a[sel][k][better]
        arg_hi[better, g] = b[sel][k][better]
        arg_ctx[better, g] = ctx[sel][k][better]
