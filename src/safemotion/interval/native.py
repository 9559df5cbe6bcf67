"""The interval tape as generated C: the same CasADi SX instruction tape and the same rules as
`interval.arith`, one straight-line program per box instead of one NumPy call per instruction.

Rounding is done as in `arith`: round-to-nearest is assumed (checked at import there), and every
correctly rounded operation (+, −, ×, ÷, √) is widened by one `nextafter` step outward, every libm
function (sin, cos, tan, exp, log, pow) by four — glibc documents these within 1–2 ulp. The C is compiled
with `-ffp-contract=off` (no fused multiply-add changing what was rounded) and without fast-math, so
IEEE semantics (±inf, NaN) hold; a NaN output becomes the entire line, as in the NumPy walker. The
shared library is cached on disk by the hash of its source (`model.compiled.cache_dir`). Where no C
compiler exists, `native_tape` returns None and the NumPy walker is used. Opt-in for now
(`SAFEMOTION_INTERVAL=native`, see `IntervalTape.of`): measured 2.6× faster certificates of the library's
optimal motions (R1-L1 swing 251 vs 670 ms, transfer 478 vs 1244 ms, identical bounds), but gcc -O2 needs
11 s (single support, 7,775 instructions) to 20 s (double support, 13,421) per new tape, even split into
CHUNK-instruction functions (one body: 73 s and 7 min); -O0 is slower than NumPy.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from safemotion.errors import UnsupportedOperation
from safemotion.model.compiled import cache_dir

FLAGS = ("-O2", "-shared", "-fPIC", "-ffp-contract=off", "-fno-fast-math")
CHUNK = 200  # instructions per generated C function

RUNTIME = r"""
#include <math.h>
#include <stdint.h>
#include <string.h>
/* nextafter(x, +inf) and nextafter(x, -inf) by the bit pattern (IEEE 754 binary64; NaN and the
   infinities towards which we step stay as they are) — glibc's nextafter is an out-of-line call. */
static inline double UP(double x) {
  if (x != x || x == INFINITY) return x;
  if (x == 0) return 4.9406564584124654e-324;
  int64_t i; memcpy(&i, &x, 8); i += (x > 0) ? 1 : -1; memcpy(&x, &i, 8); return x; }
static inline double DN(double x) { return -UP(-x); }
#define PI_LO 3.141592653589793
static inline double dn4(double x) { return DN(DN(DN(DN(x)))); }
static inline double up4(double x) { return UP(UP(UP(UP(x)))); }
static inline double mn(double a, double b) { return a != a ? a : (b != b ? b : (a < b ? a : b)); }
static inline double mx(double a, double b) { return a != a ? a : (b != b ? b : (a > b ? a : b)); }
static inline void add_(double al, double ah, double bl, double bh, double* l, double* h) { *l = DN(al + bl); *h = UP(ah + bh); }
static inline void sub_(double al, double ah, double bl, double bh, double* l, double* h) { *l = DN(al - bh); *h = UP(ah - bl); }
static inline void mul_(double al, double ah, double bl, double bh, double* l, double* h) {
  double p0 = al * bl, p1 = al * bh, p2 = ah * bl, p3 = ah * bh;
  *l = DN(mn(mn(p0, p1), mn(p2, p3))); *h = UP(mx(mx(p0, p1), mx(p2, p3))); }
static inline void inv_(double al, double ah, double* l, double* h) {
  if (al <= 0 && ah >= 0) { *l = -INFINITY; *h = INFINITY; return; }
  *l = DN(1.0 / ah); *h = UP(1.0 / al); }
static inline void div_(double al, double ah, double bl, double bh, double* l, double* h) {
  if (bl <= 0 && bh >= 0) { *l = -INFINITY; *h = INFINITY; return; }
  double q0 = al / bl, q1 = al / bh, q2 = ah / bl, q3 = ah / bh;
  *l = DN(mn(mn(q0, q1), mn(q2, q3))); *h = UP(mx(mx(q0, q1), mx(q2, q3))); }
static inline void sq_(double al, double ah, double* l, double* h) {
  double a2 = al * al, b2 = ah * ah;
  double lo = (al < 0 && ah > 0) ? 0.0 : mn(a2, b2);
  *l = mx(DN(lo), 0.0); *h = UP(mx(a2, b2)); }
static inline void sqrt_(double al, double ah, double* l, double* h) {
  if (ah < 0) { *l = -INFINITY; *h = INFINITY; return; }
  *l = mx(DN(sqrt(mx(al, 0.0))), 0.0); *h = UP(sqrt(mx(ah, 0.0))); }
static inline void exp_(double al, double ah, double* l, double* h) { *l = mx(dn4(exp(al)), 0.0); *h = up4(exp(ah)); }
static inline void log_(double al, double ah, double* l, double* h) {
  double lo = dn4(log(mx(al, 0.0))), hi = up4(log(mx(ah, 0.0)));
  *l = (ah < 0 || al <= 0) ? -INFINITY : lo; *h = (ah < 0) ? INFINITY : hi; }
static inline void fabs_(double al, double ah, double* l, double* h) {
  *l = (al < 0 && ah > 0) ? 0.0 : mn(fabs(al), fabs(ah)); *h = mx(fabs(al), fabs(ah)); }
static inline int phase_(double al, double ah, double phase) {
  double two_pi = 2 * PI_LO, lo = (al - phase) / two_pi, hi = (ah - phase) / two_pi;
  double slack = 1e-12 * (1.0 + fabs(lo) + fabs(hi));
  return floor(hi + slack) >= ceil(lo - slack); }
static inline void periodic_(int is_sin, double al, double ah, double* l, double* h) {
  double fa = is_sin ? sin(al) : cos(al), fb = is_sin ? sin(ah) : cos(ah);
  double lo = dn4(mn(fa, fb)), hi = up4(mx(fa, fb));
  int wide = !isfinite(al) || !isfinite(ah) || (ah - al >= 2 * PI_LO) || fabs(al) > 1e15 || fabs(ah) > 1e15;
  double top = is_sin ? PI_LO / 2 : 0.0, bottom = is_sin ? -PI_LO / 2 : PI_LO;
  *h = (wide || phase_(al, ah, top)) ? 1.0 : mn(hi, 1.0);
  *l = (wide || phase_(al, ah, bottom)) ? -1.0 : mx(lo, -1.0); }
static inline void tan_(double al, double ah, double* l, double* h) {
  double lo = dn4(tan(al)), hi = up4(tan(ah));
  double kl = (al - PI_LO / 2) / PI_LO, kh = (ah - PI_LO / 2) / PI_LO, slack = 1e-12 * (1.0 + fabs(kl) + fabs(kh));
  int pole = floor(kh + slack) >= ceil(kl - slack) || fabs(al) > 1e15 || fabs(ah) > 1e15 || !isfinite(al) || !isfinite(ah);
  *l = pole ? -INFINITY : lo; *h = pole ? INFINITY : hi; }
static void constpow_(double al, double ah, double c, double* l, double* h) {
  if (fabs(c) <= 64 && c == (double)(long)c) {
    long n = (long)c;
    if (n == 0) { *l = 1.0; *h = 1.0; return; }
    if (n == 1) { *l = al; *h = ah; return; }
    if (n == 2) { sq_(al, ah, l, h); return; }
    if (n < 0) { double pl, ph; constpow_(al, ah, (double)(-n), &pl, &ph); inv_(pl, ph, l, h); return; }
    double pa = pow(al, (double)n), pb = pow(ah, (double)n);
    if (n % 2) { *l = dn4(pa); *h = up4(pb); return; }
    double lo = (al < 0 && ah > 0) ? 0.0 : mn(pa, pb);
    *l = mx(dn4(lo), 0.0); *h = up4(mx(pa, pb)); return; }
  double pa = pow(mx(al, 0.0), c), pb = pow(mx(ah, 0.0), c);
  double lo = dn4(mn(pa, pb)), hi = up4(mx(pa, pb));
  *l = (ah < 0) ? -INFINITY : mx(lo, 0.0); *h = (ah < 0) ? INFINITY : hi; }
static inline void pow_(double al, double ah, double bl, double bh, double* l, double* h) {
  if (bl == bh && isfinite(bl) && bl == nearbyint(bl)) { constpow_(al, ah, bl, l, h); return; }
  double gl, gh, ml, mh; log_(al, ah, &gl, &gh); mul_(bl, bh, gl, gh, &ml, &mh); exp_(ml, mh, l, h); }
static inline void truth_(double al, double ah, double* certain, double* possible) {
  int may_be_zero = !((al > 0) || (ah < 0)), is_zero = (al == 0) && (ah == 0);
  *certain = may_be_zero ? 0.0 : 1.0; *possible = is_zero ? 0.0 : 1.0; }
static inline void lt_(double al, double ah, double bl, double bh, double* l, double* h) { *l = ah < bl; *h = !(al >= bh); }
static inline void le_(double al, double ah, double bl, double bh, double* l, double* h) { *l = ah <= bl; *h = !(al > bh); }
static inline void eq_(double al, double ah, double bl, double bh, double* l, double* h) {
  *l = (al == ah) && (bl == bh) && (al == bl); *h = !((al > bh) || (bl > ah)); }
static inline void ne_(double al, double ah, double bl, double bh, double* l, double* h) {
  double el, eh; eq_(al, ah, bl, bh, &el, &eh); *l = 1.0 - eh; *h = 1.0 - el; }
static inline void not_(double al, double ah, double* l, double* h) {
  double c, p; truth_(al, ah, &c, &p); *l = 1.0 - p; *h = 1.0 - c; }
static inline void and_(double al, double ah, double bl, double bh, double* l, double* h) {
  double ac, ap, bc, bp; truth_(al, ah, &ac, &ap); truth_(bl, bh, &bc, &bp); *l = mn(ac, bc); *h = mn(ap, bp); }
static inline void or_(double al, double ah, double bl, double bh, double* l, double* h) {
  double ac, ap, bc, bp; truth_(al, ah, &ac, &ap); truth_(bl, bh, &bc, &bp); *l = mx(ac, bc); *h = mx(ap, bp); }
static inline void ifz_(double cl, double ch, double xl, double xh, double* l, double* h) {
  double c, p; truth_(cl, ch, &c, &p);
  *l = c == 1 ? xl : (p == 1 ? mn(xl, 0.0) : 0.0); *h = c == 1 ? xh : (p == 1 ? mx(xh, 0.0) : 0.0); }
"""

_BINARY = {ca.OP_ADD: "add_", ca.OP_SUB: "sub_", ca.OP_MUL: "mul_", ca.OP_DIV: "div_", ca.OP_POW: "pow_",
           ca.OP_CONSTPOW: "pow_", ca.OP_LT: "lt_", ca.OP_LE: "le_", ca.OP_EQ: "eq_", ca.OP_NE: "ne_",
           ca.OP_AND: "and_", ca.OP_OR: "or_", ca.OP_IF_ELSE_ZERO: "ifz_"}
_UNARY = {ca.OP_SQ: "sq_", ca.OP_SQRT: "sqrt_", ca.OP_INV: "inv_", ca.OP_TAN: "tan_", ca.OP_EXP: "exp_",
          ca.OP_LOG: "log_", ca.OP_FABS: "fabs_", ca.OP_NOT: "not_"}
_ASSIGN = getattr(ca, "OP_ASSIGN", None)


def _c(v: float) -> str:
    """A C literal of a double (repr round-trips exactly)."""
    if v != v:
        return "NAN"
    if v in (float("inf"), float("-inf")):
        return "INFINITY" if v > 0 else "(-INFINITY)"
    return repr(float(v))


def c_source(function: ca.Function) -> str:
    """The C kernel of `function`'s instruction tape (module docstring); the same instruction coverage
    and constant folding as `interval.tape.IntervalTape.of`."""
    body, const_in = [], {}
    for k in range(function.n_instructions()):
        op = function.instruction_id(k)
        a = function.instruction_input(k)
        o = function.instruction_output(k)
        w = lambda i: f"L[{i}], H[{i}]"  # noqa: E731
        out = f"&L[{o[0]}], &H[{o[0]}]" if o else ""
        if op == ca.OP_CONST:
            v = function.instruction_constant(k)
            body.append(f"L[{o[0]}] = H[{o[0]}] = {_c(v)};")
            const_in[o[0]] = v
            continue
        if op == ca.OP_INPUT:
            i, nz = a[0], a[1]
            body.append(f"L[{o[0]}] = il[{i}][{nz} * ic[{i}] + (ic[{i}] == 1 ? 0 : b)]; "
                        f"H[{o[0]}] = ih[{i}][{nz} * ic[{i}] + (ic[{i}] == 1 ? 0 : b)];")
        elif op == ca.OP_OUTPUT:
            i, nz = o[0], o[1]
            s = a[0]
            body.append(f"{{ double l = L[{s}], h = H[{s}]; if (l != l || h != h) {{ l = -INFINITY; h = INFINITY; }} "
                        f"ol[{i}][{nz} * n + b] = l; oh[{i}][{nz} * n + b] = h; }}")
            continue
        elif op == _ASSIGN:
            body.append(f"L[{o[0]}] = L[{a[0]}]; H[{o[0]}] = H[{a[0]}];")
        elif op == ca.OP_NEG:
            body.append(f"{{ double l = -H[{a[0]}], h = -L[{a[0]}]; L[{o[0]}] = l; H[{o[0]}] = h; }}")
        elif op == ca.OP_TWICE:
            body.append(f"L[{o[0]}] = L[{a[0]}] * 2.0; H[{o[0]}] = H[{a[0]}] * 2.0;")
        elif op in (ca.OP_SIN, ca.OP_COS):
            body.append(f"periodic_({int(op == ca.OP_SIN)}, {w(a[0])}, {out});")
        elif op in (ca.OP_FMIN, ca.OP_FMAX):
            f = "mn" if op == ca.OP_FMIN else "mx"
            body.append(f"{{ double l = {f}(L[{a[0]}], L[{a[1]}]), h = {f}(H[{a[0]}], H[{a[1]}]); "
                        f"L[{o[0]}] = l; H[{o[0]}] = h; }}")
        elif op in _UNARY:
            body.append(f"{_UNARY[op]}({w(a[0])}, {out});")
        elif op in _BINARY:
            x, y = a[0], a[1]
            if op == ca.OP_CONSTPOW and y in const_in:
                body.append(f"constpow_({w(x)}, {_c(const_in[y])}, {out});")
            elif op == ca.OP_MUL and (x in const_in or y in const_in):
                c, other = (const_in[x], y) if x in const_in else (const_in[y], x)
                lo, hi = (f"L[{other}] * {_c(c)}", f"H[{other}] * {_c(c)}") if c >= 0 else \
                    (f"H[{other}] * {_c(c)}", f"L[{other}] * {_c(c)}")
                body.append(f"{{ double l = DN({lo}), h = UP({hi}); L[{o[0]}] = l; H[{o[0]}] = h; }}")
            elif op == ca.OP_ADD and (x in const_in or y in const_in):
                c, other = (const_in[x], y) if x in const_in else (const_in[y], x)
                body.append(f"{{ double l = DN(L[{other}] + {_c(c)}), h = UP(H[{other}] + {_c(c)}); "
                            f"L[{o[0]}] = l; H[{o[0]}] = h; }}")
            else:
                body.append(f"{{ double l, h; {_BINARY[op]}({w(x)}, {w(y)}, &l, &h); L[{o[0]}] = l; H[{o[0]}] = h; }}")
        else:
            raise UnsupportedOperation(f"{function.name()}: operation {op} (instruction {k}) has no rigorous "
                                       "interval rule in safemotion.interval")
        const_in.pop(o[0], None)
    slots = max(function.sz_w(), 1)
    # straight-line code in chunks of CHUNK instructions, one small function each: gcc's optimisation
    # time grows faster than linearly with a function's size (one 7,775-instruction body: 73 s at -O2)
    chunks = [body[i:i + CHUNK] for i in range(0, len(body), CHUNK)]
    sig = ("int n, int b, const double* const* il, const double* const* ih, const int* ic, "
           "double* const* ol, double* const* oh, double* restrict L, double* restrict H")
    parts = [f"static void chunk{j}({sig}) {{\n    " + "\n    ".join(c) + "\n}\n" for j, c in enumerate(chunks)]
    calls = "\n    ".join(f"chunk{j}(n, b, il, ih, ic, ol, oh, L, H);" for j in range(len(chunks)))
    return (RUNTIME + "\n".join(parts) +
            "\nvoid kernel(int n, const double* const* il, const double* const* ih, const int* ic, "
            "double* const* ol, double* const* oh) {\n"
            f"  double L[{slots}], H[{slots}];\n  for (int b = 0; b < n; b++) {{\n    {calls}\n  }}\n}}\n")


class NativeTape:
    """A compiled interval program: call(inputs (lo, hi) of shape (nnz, 1 or N)) → outputs (lo, hi) (nnz, N)."""

    def __init__(self, function: ca.Function, library: Path):
        self.function = function
        self._lib = ctypes.CDLL(str(library))
        self._kernel = self._lib.kernel
        self._kernel.restype = None

    def __call__(self, rows: list[tuple[np.ndarray, np.ndarray]], n_boxes: int) -> list[tuple[np.ndarray, np.ndarray]]:
        f = self.function
        ins = [(np.ascontiguousarray(lo, dtype=float), np.ascontiguousarray(hi, dtype=float)) for lo, hi in rows]
        outs = [(np.empty((f.nnz_out(i), n_boxes)), np.empty((f.nnz_out(i), n_boxes))) for i in range(f.n_out())]
        ptr = ctypes.POINTER(ctypes.c_double)
        il = (ptr * len(ins))(*[lo.ctypes.data_as(ptr) for lo, _ in ins])
        ih = (ptr * len(ins))(*[hi.ctypes.data_as(ptr) for _, hi in ins])
        ic = (ctypes.c_int * len(ins))(*[lo.shape[1] for lo, _ in ins])
        ol = (ptr * len(outs))(*[lo.ctypes.data_as(ptr) for lo, _ in outs])
        oh = (ptr * len(outs))(*[hi.ctypes.data_as(ptr) for _, hi in outs])
        self._kernel(ctypes.c_int(n_boxes), il, ih, ic, ol, oh)
        return outs


def native_tape(function: ca.Function) -> NativeTape | None:
    """The compiled interval program of `function` (cached by source hash), or None without a C compiler
    or when compiling fails (the caller then walks the tape in NumPy)."""
    compiler = shutil.which(os.environ.get("CC", "gcc")) or shutil.which("cc")
    if compiler is None:
        return None
    source = c_source(function)
    digest = hashlib.sha256((source + " ".join(FLAGS)).encode()).hexdigest()[:20]
    target = cache_dir() / f"interval_{function.name()}_{digest}.so"
    if not target.exists():
        target.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory() as tmp:
            src, out = Path(tmp) / "tape.c", Path(tmp) / "tape.so"
            src.write_text(source)
            result = subprocess.run([compiler, *FLAGS, str(src), "-o", str(out), "-lm"], capture_output=True, text=True)
            if result.returncode != 0:
                return None
            partial = target.with_suffix(f".{os.getpid()}.tmp")
            shutil.copyfile(out, partial)
            os.replace(partial, target)
    return NativeTape(function, target)
