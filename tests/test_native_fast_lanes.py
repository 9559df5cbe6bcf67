"""The compiled interpreter's fast lanes (`interval.native`: +, −, ×, ×c, +c a vector of lanes at a time where
every rounded result is normal) against its scalar rules, bit for bit: the same boxes evaluated once packed
(each vector of lanes all normal: the fast path) and once each beside exact zeros (which send its vector to
the scalar rules), on random and adversarial intervals."""

import casadi as ca
import numpy as np
import pytest

from safemotion.interval.tape import IntervalTape

SPREAD = 8  # lanes per box when spread out: a multiple of every vector width the interpreter uses (4, 8)
TINY = 2.0**-511


def _tape() -> IntervalTape:
    x = ca.SX.sym("x", 4)
    rows = [
        x[0] + x[1],
        x[0] - x[1],
        x[0] * x[1],
        x[2] * x[3],
        x[0] * 3.5,
        x[1] * -2.25,
        x[2] * 1e-160,
        x[0] + 2.5,
        x[1] - 1e300,
        (x[0] * x[1]) * (x[2] - x[3]) + x[0] * x[3],
    ]
    tape = IntervalTape.of(ca.Function("fast_lanes", [x], [ca.vertcat(*rows)]), native=True)
    if tape.native is None:
        pytest.skip("no C compiler: no compiled interpreter")
    return tape


def _intervals(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) (4, n): magnitudes 1e-170 … 1e170, some at TINY, the overflow edge, ±inf or 0; no NaN."""
    lo = rng.standard_normal((4, n)) * 10.0 ** rng.integers(-170, 170, (4, n))
    edge = np.array(
        [
            TINY,
            -TINY,
            np.nextafter(TINY, 1.0),
            1.7976931348623157e308,
            -1.7976931348623157e308,
            np.inf,
            -np.inf,
            0.0,
            1e-160,
            1.0,
        ]
    )
    pick = rng.random((4, n)) < 0.05
    lo[pick] = rng.choice(edge, int(pick.sum()))
    width = rng.choice([0.0, 1e-300, 1e-12, 1.0, 1e200], (4, n)) * rng.random((4, n))
    hi = lo + width
    hi = np.where(np.isnan(hi), lo, hi)
    return np.minimum(lo, hi), np.maximum(lo, hi)


@pytest.mark.parametrize("seed", range(6))
def test_fast_lanes_agree_bit_for_bit_with_the_scalar_rules(seed):
    tape = _tape()
    rng = np.random.default_rng(seed)
    n = 301  # not a multiple of the vector width: the last lanes of a block too
    lo, hi = _intervals(rng, n)
    if seed % 2 == 0:  # mostly normal lanes: the fast path taken almost everywhere
        lo, hi = np.sort(rng.standard_normal((2, 4, n)), axis=0)
    ((packed_lo, packed_hi),) = tape((lo, hi))
    # each box alone in its vector of lanes, its mates exact zeros: every vector runs the scalar rules
    spread_lo, spread_hi = np.zeros((4, n * SPREAD)), np.zeros((4, n * SPREAD))
    spread_lo[:, ::SPREAD], spread_hi[:, ::SPREAD] = lo, hi
    ((s_lo, s_hi),) = tape((spread_lo, spread_hi))
    assert np.array_equal(packed_lo.view(np.int64), s_lo[:, ::SPREAD].view(np.int64))
    assert np.array_equal(packed_hi.view(np.int64), s_hi[:, ::SPREAD].view(np.int64))
    assert np.all(packed_lo <= packed_hi)
