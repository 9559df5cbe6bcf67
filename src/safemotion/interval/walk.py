"""The NumPy walker's program: a tape's instructions run a level at a time (`interval.tape`).

Each instruction's result gets its own value (the tape's reused work slots renamed away), and its level is
one more than its operands' deepest. The instructions of one level and one rule are independent, so they
run as one NumPy call on a (k, N) array: their operand rows gathered from the work arrays, the results
scattered back. Only rules applied element by element with IEEE operations (+ − × ÷ √, min, max,
comparisons, nextafter) are batched so, which gives each instruction the bits it gets alone; the libm
functions (sin, cos, tan, exp, log, pow) run one instruction at a time on arrays shaped as the instruction
walk shaped them: one entry per box, or one when the value depends only on inputs shared by every box.
Work rows are reused once every reader of a value has run.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass

import numpy as np

from safemotion.interval import arith as ia

# rules computed element by element with IEEE operations: run on many rows at once
BATCHED = frozenset(
    {
        ia.add, ia.sub, ia.mul, ia.div, ia.fmin, ia.fmax, ia.lt, ia.le, ia.eq, ia.ne, ia.and_, ia.or_,
        ia.if_else_zero, ia.neg, ia.sq, ia.twice, ia.sqrt, ia.inv, ia.fabs, ia.not_,
    }
)  # fmt: skip
OUTPUT = 1 << 62  # the level at which outputs are read: after every step


def _index(rows: list[int]) -> slice | np.ndarray:
    """Rows as a slice when they are consecutive (a view, no copy), else as an index array."""
    start = rows[0] if rows else 0
    if rows == list(range(start, start + len(rows))):
        return slice(start, start + len(rows))
    return np.array(rows)


def _mul_const(c: np.ndarray, positive: bool, al, ah):
    """[a]·c for constants c of one sign, one per row (`interval.tape`'s rule for a constant factor)."""
    return ia._out1(al * c, ah * c) if positive else ia._out1(ah * c, al * c)


def _add_const(c: np.ndarray, al, ah):
    return ia._out1(al + c, ah + c)


@dataclass
class _Op:
    """One instruction renamed: its rule and parameter, operand values, result value and level."""

    kind: str  # "fn" (a rule of arith), "mulc", "addc" or "constpow"
    fn: object
    param: float | None
    args: tuple[int, ...]
    out: int
    level: int


@dataclass(frozen=True)
class Program:
    """The steps of a tape, each (kind, …) over work rows; run by `run`."""

    steps: tuple
    n_rows: int
    outputs: tuple  # (output index, nz index array, row index array)

    @staticmethod
    def of(code: tuple) -> "Program":
        """The program of an `IntervalTape`'s code."""
        return _Builder(code).program()

    def run(self, rows: list, n_boxes: int, outs: list) -> None:
        """Fill `outs` (one (lo, hi) pair of (nnz, n_boxes) arrays per output) from the inputs `rows`."""
        per_box = sum(1 << i for i, (lo, _) in enumerate(rows) if lo.shape[1] != 1)
        wl, wh = np.empty((self.n_rows, n_boxes)), np.empty((self.n_rows, n_boxes))
        for step in self.steps:
            _RUN[step[0]](step, rows, wl, wh, per_box)
        for i, nz, r in self.outputs:
            outs[i][0][nz], outs[i][1][nz] = wl[r], wh[r]


class _Builder:
    """Renames a tape's slots to values, levels them, groups them into steps and gives them rows."""

    def __init__(self, code: tuple):
        self.ops: list[_Op] = []
        self.consts: list[tuple[int, float]] = []  # (value, constant)
        self.inputs: dict[int, list[tuple[int, int]]] = defaultdict(list)  # input → [(value, nz)]
        self.level: list[int] = []  # per value
        self.mask: list[int] = []  # per value: the inputs it depends on, one bit each
        self.outputs: dict[tuple[int, int], int] = {}  # (output, nz) → value
        self._rename(code)

    def _value(self, level: int, mask: int) -> int:
        self.level.append(level)
        self.mask.append(mask)
        return len(self.level) - 1

    def _rename(self, code: tuple) -> None:
        slot: dict[int, int] = {}
        for ins in code:
            kind, o = ins[0], ins[1]
            if kind == "const":
                slot[o] = self._value(0, 0)
                self.consts.append((slot[o], ins[2]))
            elif kind == "input":
                slot[o] = self._value(0, 1 << ins[2])
                self.inputs[ins[2]].append((slot[o], ins[3]))
            elif kind == "output":  # ("output", slot, output index, nz)
                self.outputs[(ins[2], ins[3])] = slot[o]
            elif kind == "assign":
                slot[o] = slot[ins[2]]
            else:  # ("fn", out, fn, *args) or (kind, out, constant, arg)
                fn, param = (ins[2], None) if kind == "fn" else (None, ins[2])
                args = tuple(slot[a] for a in ins[3:])
                level = 1 + max(self.level[a] for a in args)
                mask = 0
                for a in args:
                    mask |= self.mask[a]
                value = self._value(level, mask)
                self.ops.append(_Op(kind, fn, param, args, value, level))
                slot[o] = value

    def _groups(self) -> dict[int, list[list[_Op]]]:
        """Per level, the ops run together: one group per batched rule (constant factors by sign), one
        op per group otherwise."""
        by_key: dict[tuple, list[_Op]] = defaultdict(list)
        for n, op in enumerate(self.ops):
            if op.kind == "fn" and op.fn in BATCHED:
                key = (op.level, "fn", op.fn)
            elif op.kind in ("mulc", "addc"):
                key = (op.level, op.kind, op.kind == "mulc" and op.param >= 0)
            else:
                key = (op.level, "single", n)
            by_key[key].append(op)
        levels: dict[int, list[list[_Op]]] = defaultdict(list)
        for key, group in by_key.items():
            levels[key[0]].append(group)
        return levels

    def program(self) -> Program:
        levels = self._groups()
        last_read = list(self.level)  # a value nobody reads is free after its own level
        for op in self.ops:
            for a in op.args:
                last_read[a] = max(last_read[a], op.level)
        for v in self.outputs.values():
            last_read[v] = OUTPUT
        rows = _Rows(last_read)
        steps = [self._input_step(i, rows) for i in sorted(self.inputs)]
        if self.consts:
            values, constants = zip(*self.consts)
            steps.append(("const", _index(rows.take(values)), np.array(constants)[:, None]))
        for level in sorted(levels):
            rows.free_before(level)
            steps += [self._step(group, rows) for group in levels[level]]
        outputs = defaultdict(list)
        for (i, nz), v in sorted(self.outputs.items()):
            outputs[i].append((nz, rows.row[v]))
        reads = tuple((i, *map(np.array, zip(*pairs))) for i, pairs in outputs.items())  # (i, nz, rows)
        return Program(tuple(steps), rows.n_rows, reads)

    def _input_step(self, i: int, rows: "_Rows") -> tuple:
        values, nz = zip(*self.inputs[i])
        return ("input", i, _index(rows.take(values)), np.array(nz))

    def _step(self, group: list[_Op], rows: "_Rows") -> tuple:
        op = group[0]
        if op.kind == "constpow" or (op.kind == "fn" and op.fn not in BATCHED):
            return self._single(op, rows)
        args = tuple(_index([rows.row[g.args[k]] for g in group]) for k in range(len(op.args)))
        out = _index(rows.take([g.out for g in group]))
        if op.kind == "fn":
            return ("batch", op.fn, out, args)
        if op.kind in ("mulc", "addc"):
            c = np.array([g.param for g in group])[:, None]
        return ("mulc", c, op.param >= 0, out, args) if op.kind == "mulc" else ("addc", c, out, args)

    def _single(self, op: _Op, rows: "_Rows") -> tuple:
        args = tuple(rows.row[a] for a in op.args)
        (out,) = rows.take([op.out])
        masks = tuple(self.mask[a] for a in op.args)
        fn = op.fn if op.kind == "fn" else (lambda lo, hi, c=op.param: ia.constpow(lo, hi, c))
        return ("single", fn, out, args, masks)


class _Rows:
    """Work rows given to values: a step's results in consecutive rows (written as one slice), the smallest
    free run that holds them; a value's row is free once its last reader's level has run."""

    def __init__(self, last_read: list[int]):
        self.last_read = last_read
        self.row: dict[int, int] = {}
        self.free = np.zeros(0, dtype=bool)
        self.held: dict[int, list[int]] = defaultdict(list)  # last reading level → rows

    @property
    def n_rows(self) -> int:
        return self.free.size

    def take(self, values) -> list[int]:
        """Consecutive rows for `values`."""
        start = self._run(len(values))
        self.free = np.concatenate([self.free, np.ones(max(0, start + len(values) - self.n_rows), bool)])
        self.free[start : start + len(values)] = False
        for r, v in enumerate(values, start):
            self.row[v] = r
            self.held[self.last_read[v]].append(r)
        return list(range(start, start + len(values)))

    def _run(self, k: int) -> int:
        """The start of the smallest run of at least k free rows, else of the free rows that end the array
        (new rows follow them)."""
        edges = np.flatnonzero(np.diff(np.concatenate([[False], self.free, [False]]).astype(np.int8)))
        starts, lengths = edges[::2], edges[1::2] - edges[::2]
        fits = lengths >= k
        if fits.any():
            return int(starts[fits][np.argmin(lengths[fits])])
        return int(starts[-1]) if starts.size and starts[-1] + lengths[-1] == self.n_rows else self.n_rows

    def free_before(self, level: int) -> None:
        """Free the rows of values last read before `level`."""
        for done in [k for k in self.held if k < level]:
            self.free[self.held.pop(done)] = True


def _run_input(step, rows, wl, wh, per_box) -> None:
    _, i, out, nz = step
    wl[out], wh[out] = rows[i][0][nz], rows[i][1][nz]


def _run_const(step, rows, wl, wh, per_box) -> None:
    _, out, c = step
    wl[out] = wh[out] = c


def _run_batch(step, rows, wl, wh, per_box) -> None:
    _, fn, out, args = step
    wl[out], wh[out] = fn(*(w[a] for a in args for w in (wl, wh)))


def _run_mulc(step, rows, wl, wh, per_box) -> None:
    _, c, positive, out, (a,) = step
    wl[out], wh[out] = _mul_const(c, positive, wl[a], wh[a])


def _run_addc(step, rows, wl, wh, per_box) -> None:
    _, c, out, (a,) = step
    wl[out], wh[out] = _add_const(c, wl[a], wh[a])


def _run_single(step, rows, wl, wh, per_box) -> None:
    """One instruction on fresh arrays of one entry per box, or of one entry when its operand is shared."""
    _, fn, out, args, masks = step
    operands = []
    for a, mask in zip(args, masks):
        width = None if mask & per_box else 1
        operands += [wl[a, :width].copy(), wh[a, :width].copy()]
    wl[out], wh[out] = fn(*operands)


_RUN = {
    "input": _run_input,
    "const": _run_const,
    "batch": _run_batch,
    "mulc": _run_mulc,
    "addc": _run_addc,
    "single": _run_single,
}
