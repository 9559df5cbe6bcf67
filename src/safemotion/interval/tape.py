"""Evaluate a CasADi SX Function on intervals by walking its instruction tape (docs/DESIGN.md decision 2).

The tape is the Function's own algorithm: `instruction_id/input/output/constant` per instruction,
work slots reused (so instructions run in tape order). Each slot holds an interval array (lo, hi) of
length N — one entry per box — or of length 1 when it depends only on inputs shared by every box,
which NumPy broadcasts. An operation without a rigorous rule raises `UnsupportedOperation`.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from safemotion.errors import InvalidInput, UnsupportedOperation
from safemotion.interval import arith as ia
from safemotion.interval.walk import Program

_OP_NAMES = {getattr(ca, k): k for k in dir(ca) if k.startswith("OP_")}

_BINARY = {
    ca.OP_ADD: ia.add,
    ca.OP_SUB: ia.sub,
    ca.OP_MUL: ia.mul,
    ca.OP_DIV: ia.div,
    ca.OP_FMIN: ia.fmin,
    ca.OP_FMAX: ia.fmax,
    ca.OP_POW: ia.pow_,
    ca.OP_CONSTPOW: ia.pow_,
    ca.OP_LT: ia.lt,
    ca.OP_LE: ia.le,
    ca.OP_EQ: ia.eq,
    ca.OP_NE: ia.ne,
    ca.OP_AND: ia.and_,
    ca.OP_OR: ia.or_,
    ca.OP_IF_ELSE_ZERO: ia.if_else_zero,
}
_UNARY = {
    ca.OP_NEG: ia.neg,
    ca.OP_SQ: ia.sq,
    ca.OP_TWICE: ia.twice,
    ca.OP_SQRT: ia.sqrt,
    ca.OP_INV: ia.inv,
    ca.OP_SIN: ia.sin,
    ca.OP_COS: ia.cos,
    ca.OP_TAN: ia.tan,
    ca.OP_EXP: ia.exp,
    ca.OP_LOG: ia.log,
    ca.OP_FABS: ia.fabs,
    ca.OP_NOT: ia.not_,
}
_ASSIGN = getattr(ca, "OP_ASSIGN", None)


@dataclass(frozen=True)
class IntervalTape:
    """A compiled interval program for one SX Function."""

    function: ca.Function
    code: tuple  # (kind, out slot, args…): `instructions`
    n_slots: int
    native: object = None  # the same tape for the compiled interpreter (`interval.native`), used when present
    program: Program | None = None  # the NumPy walker's (`interval.walk`), used otherwise

    @staticmethod
    def of(function: ca.Function, native: bool | None = None) -> "IntervalTape":
        """The tape of an SX Function, run by the compiled interpreter (`interval.native`: vectorised over
        boxes, 3–8× faster than NumPy) where a C compiler exists, else by the NumPy walker, which stays the
        reference (`walker()`). `native=None`: as the environment says — SAFEMOTION_INTERVAL=numpy walks the
        tape in NumPy, anything else compiles."""
        if not function.is_a("SXFunction"):
            raise InvalidInput(f"interval evaluation needs an SX Function, got {function.class_name()}")
        if native is None:
            import os

            native = os.environ.get("SAFEMOTION_INTERVAL", "native") != "numpy"
        if native:
            from safemotion.interval.native import native_tape

            compiled = native_tape(function)
            if compiled is not None:  # the walker's program is built when asked for (`walker()`)
                return IntervalTape(function, (), function.sz_w(), compiled)
        code = instructions(function)
        return IntervalTape(function, code, function.sz_w(), None, Program.of(code))

    def walker(self) -> "IntervalTape":
        """This tape without its compiled program: the NumPy reference."""
        return (
            IntervalTape(self.function, self.code, self.n_slots, None, self.program)
            if self.program is not None
            else IntervalTape.of(self.function, native=False)
        )

    def __call__(self, *inputs) -> list[tuple[np.ndarray, np.ndarray]]:
        """Evaluate on interval inputs, one per Function input: each a pair (lo, hi) of arrays of shape
        (nnz,) (shared by every box) or (nnz, N) (one column per box), or a plain array (a point).
        Returns one (lo, hi) pair of shape (nnz, N) per output (N = 1 when every input is shared);
        NaN anywhere (an undefined operation) becomes the entire line."""
        f = self.function
        if len(inputs) != f.n_in():
            raise InvalidInput(f"{f.name()} takes {f.n_in()} inputs, got {len(inputs)}")
        rows = []
        n_boxes = 1
        for i, value in enumerate(inputs):
            lo, hi = value if isinstance(value, tuple) else (value, value)
            lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
            nnz = f.nnz_in(i)
            if lo.shape != hi.shape or lo.shape[:1] != (nnz,) or lo.ndim > 2:
                raise InvalidInput(
                    f"input {f.name_in(i)!r} must have shape ({nnz},) or ({nnz}, N), got {lo.shape}"
                )
            if np.any(lo > hi):
                raise InvalidInput(f"input {f.name_in(i)!r} has an empty interval (lo > hi)")
            if lo.ndim == 1:
                lo, hi = lo[:, None], hi[:, None]
            if lo.shape[1] != 1:
                if n_boxes not in (1, lo.shape[1]):
                    raise InvalidInput(f"inputs disagree on the number of boxes ({n_boxes} vs {lo.shape[1]})")
                n_boxes = lo.shape[1]
            rows.append((lo, hi))
        if self.native is not None:
            return self.native(rows, n_boxes)
        outs = [
            (np.empty((f.nnz_out(i), n_boxes)), np.empty((f.nnz_out(i), n_boxes))) for i in range(f.n_out())
        ]
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # ±inf and NaN are handled
            self.program.run(rows, n_boxes, outs)
        for lo, hi in outs:
            bad = np.isnan(lo) | np.isnan(hi)
            lo[bad], hi[bad] = -np.inf, np.inf
        return outs


def instructions(function: ca.Function) -> tuple:
    """The walker's code of an SX Function: per instruction ("const", out, value), ("input", out, input,
    nz), ("output", slot, output, nz), ("assign", out, arg), ("fn", out, rule of `arith`, *args), or a rule
    with a constant operand: ("mulc" | "addc" | "constpow", out, constant, arg)."""
    code = []
    const_in: dict[int, float] = {}  # slot → constant value currently held
    for k in range(function.n_instructions()):
        op = function.instruction_id(k)
        args = function.instruction_input(k)
        outs = function.instruction_output(k)
        if op == ca.OP_CONST:
            value = function.instruction_constant(k)
            code.append(("const", outs[0], value))
            const_in[outs[0]] = value
            continue
        if op == ca.OP_INPUT:
            code.append(("input", outs[0], args[0], args[1]))
        elif op == ca.OP_OUTPUT:
            code.append(("output", args[0], outs[0], outs[1]))
            continue
        elif op == _ASSIGN:
            code.append(("assign", outs[0], args[0]))
        elif op in _UNARY:
            code.append(("fn", outs[0], _UNARY[op], args[0]))
        elif op in _BINARY:
            code.append(_binary(op, outs[0], args[0], args[1], const_in))
        else:
            raise UnsupportedOperation(
                f"{function.name()}: operation {_OP_NAMES.get(op, op)} (instruction {k}) has no "
                "rigorous interval rule in safemotion.interval"
            )
        const_in.pop(outs[0], None)
    return tuple(code)


def _binary(op: int, o: int, a: int, b: int, const_in: dict[int, float]) -> tuple:
    """A binary instruction; a constant exponent, factor or term gets its own rule."""
    if op == ca.OP_CONSTPOW and b in const_in:
        return ("constpow", o, const_in[b], a)
    if op in (ca.OP_MUL, ca.OP_ADD) and (a in const_in or b in const_in):
        c, other = (const_in[a], b) if a in const_in else (const_in[b], a)
        return ("mulc" if op == ca.OP_MUL else "addc", o, c, other)
    return ("fn", o, _BINARY[op], a, b)


# operations that are not C∞ on an open domain (kinks and jumps)
NON_SMOOTH = frozenset(
    {
        ca.OP_FMIN,
        ca.OP_FMAX,
        ca.OP_FABS,
        ca.OP_LT,
        ca.OP_LE,
        ca.OP_EQ,
        ca.OP_NE,
        ca.OP_AND,
        ca.OP_OR,
        ca.OP_NOT,
        ca.OP_IF_ELSE_ZERO,
    }
)


def is_smooth(function: ca.Function) -> bool:
    """Whether `function` is C² on every box where the interval enclosures of its first two derivatives
    are finite: no operation of NON_SMOOTH, and powers only to constant integer exponents. The remaining
    operations are C∞ on open domains whose boundaries (√0, 1/0, log 0, a pole of tan, x⁻ⁿ at 0) make the
    enclosure of a derivative infinite; x^2.5 would not (finite second derivative up to the edge of its
    domain, so a box could straddle a gap of the domain with finite enclosures)."""
    constants = {}
    for k in range(function.n_instructions()):
        op, out = function.instruction_id(k), function.instruction_output(k)
        if op in NON_SMOOTH:
            return False
        if op in (ca.OP_POW, ca.OP_CONSTPOW):
            exponent = constants.get(function.instruction_input(k)[1])
            if exponent is None or exponent != round(exponent):
                return False
        if op == ca.OP_CONST:
            constants[out[0]] = function.instruction_constant(k)
        elif out:
            constants.pop(out[0], None)
    return True


def evaluate(function: ca.Function, *inputs) -> list[tuple[np.ndarray, np.ndarray]]:
    """One-shot interval evaluation of an SX Function (compile the tape once with `IntervalTape.of`
    when evaluating the same function repeatedly)."""
    return IntervalTape.of(function)(*inputs)
