"""The interval tape run by compiled code: the same CasADi SX instruction tape and the same rules as
`interval.arith`, executed by one C interpreter vectorised over boxes (each instruction applied to a
block of BLOCK boxes in one tight loop) instead of one NumPy call per instruction.

The interpreter is one fixed C source, compiled once per machine and cached on disk by the hash of its
source and flags (`model.compiled.cache_dir`); a tape is only encoded (opcode, output slot, two argument
slots and a constant per instruction), so a new tape costs no compilation. Rounding is done as in
`arith`: round-to-nearest is assumed (checked at import there), and every correctly rounded operation
(+, −, ×, ÷, √) is widened by one `nextafter` step outward (by the bit pattern), every libm function
(sin, cos, tan, exp, log, pow) by four — glibc documents these within 1–2 ulp. The C is compiled with
`-ffp-contract=off` (no fused multiply-add changing what was rounded) and without fast-math, so IEEE
semantics (±inf, NaN) hold; a NaN output becomes the entire line, as in the NumPy walker. Where no C
compiler exists, `native_tape` returns None and the NumPy walker (the reference) is used.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
import warnings
from functools import lru_cache
from pathlib import Path

import casadi as ca
import numpy as np

from safemotion.atomic import atomic_path
from safemotion.errors import UnsupportedOperation
from safemotion.model.compiled import CacheWarning, cache_dir

# IEEE semantics kept: no contraction into fused multiply-adds, no fast-math. This CPU's own vector
# instructions (512-bit vectors where it has them: 2.3× faster than 256-bit here); where those flags are
# refused (another architecture, another compiler), the portable ones.
PORTABLE = ("-O3", "-shared", "-fPIC", "-ffp-contract=off", "-fno-fast-math")
FLAGS = (*PORTABLE, "-march=native", "-mprefer-vector-width=512")
BLOCK = 128  # boxes per block: a block's work slots stay in cache

# The C sources below are plain (not raw) strings: a backslash ending a line joins it to the next in the
# string itself, so long lines are split without changing the source (hashed for the cache). Put no other
# backslash in them.
RUNTIME = """
#include <math.h>
#include <stdint.h>
#include <string.h>
/* nextafter(x, +inf) and nextafter(x, -inf) by the bit pattern (IEEE 754 binary64; NaN and the
   infinities towards which we step stay as they are) — glibc's nextafter is an out-of-line call. */
/* UP(x) ≥ x: the next double up (by the bit pattern), and, so that no subnormal is ever computed with
   (each costs the CPU ~100 cycles, and a tape fed one keeps producing them), a result within TINY of 0
   is rounded up to TINY or to 0: bounds are either 0 or at least TINY = 2^-511 ≈ 1.5e-154 in magnitude,
   whose products do not underflow. Written branch-free (selects), so that lane loops vectorise. */
#define TINY 1.4916681462400413e-154
static inline double UP(double x) {
  uint64_t i; memcpy(&i, &x, 8); i += 1 - ((i >> 63) << 1); double r; memcpy(&r, &i, 8); \
 /* ±1 ulp away from 0 */
  r = (x > -TINY && x < TINY) ? (x < 0 ? 0.0 : TINY) : r;
  return (x != x || x == INFINITY) ? x : r; }
static inline double DN(double x) { return -UP(-x); }
#define PI_LO 3.141592653589793
static inline double dn4(double x) { return DN(DN(DN(DN(x)))); }
static inline double up4(double x) { return UP(UP(UP(UP(x)))); }
static inline double mn(double a, double b) { return a != a ? a : (b != b ? b : (a < b ? a : b)); }
static inline double mx(double a, double b) { return a != a ? a : (b != b ? b : (a > b ? a : b)); }
/* A sum that rounds to 0 is exactly 0 (IEEE gradual underflow makes small sums exact): not widened, so
   that exact zeros (a coefficient at rest, a zero-width derivative term) do not become subnormals, which
   cost the CPU ~100 cycles per operation from then on. */
static inline double DZ(double x) { return x == 0 ? 0.0 : DN(x); }
static inline double UZ(double x) { return x == 0 ? 0.0 : UP(x); }
static inline void add_(double al, double ah, double bl, double bh, double* l, double* h) { \
*l = DZ(al + bl); *h = UZ(ah + bh); }
static inline void sub_(double al, double ah, double bl, double bh, double* l, double* h) { \
*l = DZ(al - bh); *h = UZ(ah - bl); }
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
static inline void exp_(double al, double ah, double* l, double* h) { \
*l = mx(dn4(exp(al)), 0.0); *h = up4(exp(ah)); }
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
  double kl = (al - PI_LO / 2) / PI_LO, kh = (ah - PI_LO / 2) / PI_LO, \
slack = 1e-12 * (1.0 + fabs(kl) + fabs(kh));
  int pole = floor(kh + slack) >= ceil(kl - slack) || fabs(al) > 1e15 || fabs(ah) > 1e15 || !isfinite(al) \
|| !isfinite(ah);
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
static inline void lt_(double al, double ah, double bl, double bh, double* l, double* h) { \
*l = ah < bl; *h = !(al >= bh); }
static inline void le_(double al, double ah, double bl, double bh, double* l, double* h) { \
*l = ah <= bl; *h = !(al > bh); }
static inline void eq_(double al, double ah, double bl, double bh, double* l, double* h) {
  *l = (al == ah) && (bl == bh) && (al == bl); *h = !((al > bh) || (bl > ah)); }
static inline void ne_(double al, double ah, double bl, double bh, double* l, double* h) {
  double el, eh; eq_(al, ah, bl, bh, &el, &eh); *l = 1.0 - eh; *h = 1.0 - el; }
static inline void not_(double al, double ah, double* l, double* h) {
  double c, p; truth_(al, ah, &c, &p); *l = 1.0 - p; *h = 1.0 - c; }
static inline void and_(double al, double ah, double bl, double bh, double* l, double* h) {
  double ac, ap, bc, bp; truth_(al, ah, &ac, &ap); truth_(bl, bh, &bc, &bp); *l = mn(ac, bc); \
*h = mn(ap, bp); }
static inline void or_(double al, double ah, double bl, double bh, double* l, double* h) {
  double ac, ap, bc, bp; truth_(al, ah, &ac, &ap); truth_(bl, bh, &bc, &bp); *l = mx(ac, bc); \
*h = mx(ap, bp); }
static inline void ifz_(double cl, double ch, double xl, double xh, double* l, double* h) {
  double c, p; truth_(cl, ch, &c, &p);
  *l = c == 1 ? xl : (p == 1 ? mn(xl, 0.0) : 0.0); *h = c == 1 ? xh : (p == 1 ? mx(xh, 0.0) : 0.0); }
"""

OPS = (
    "const",
    "input",
    "output",
    "copy",
    "neg",
    "twice",
    "add",
    "sub",
    "mul",
    "div",
    "addc",
    "mulc",
    "sq",
    "sqrt",
    "inv",
    "sin",
    "cos",
    "tan",
    "exp",
    "log",
    "fabs",
    "fmin",
    "fmax",
    "pow",
    "constpow",
    "lt",
    "le",
    "eq",
    "ne",
    "and",
    "or",
    "not",
    "ifz",
)
CODE = {name: k for k, name in enumerate(OPS)}

# the interpreter: per block of boxes, per instruction, one loop over the block's lanes (a function per
# operation: each loop is vectorised on its own; `ivdep`: an output slot may be an argument slot, lane
# for lane, never across lanes)
INTERPRETER = """
#define LANES _Pragma("GCC ivdep") for (int j = 0; j < nb; j++)
#define ARGS int nb, double c, double* OL, double* OH, const double* AL, const double* AH, const double* BL, \
const double* BH
#define UFN(name, f) static void k_##name(ARGS) { \
LANES { double l, h; f(AL[j], AH[j], &l, &h); OL[j] = l; OH[j] = h; } }
#define SCALAR __attribute__((optimize("no-tree-vectorize")))  /* gcc 12 -O3 fails vectorising these */
#define BFN_SCALAR(name, f) SCALAR static void k_##name(ARGS) { \
LANES { double l, h; f(AL[j], AH[j], BL[j], BH[j], &l, &h); OL[j] = l; OH[j] = h; } }
#define BFN(name, f) static void k_##name(ARGS) { \
LANES { double l, h; f(AL[j], AH[j], BL[j], BH[j], &l, &h); OL[j] = l; OH[j] = h; } }
static void k_const(ARGS) { LANES { OL[j] = c; OH[j] = c; } }
static void k_copy(ARGS) { LANES { double l = AL[j], h = AH[j]; OL[j] = l; OH[j] = h; } }
static void k_neg(ARGS) { LANES { double l = -AH[j], h = -AL[j]; OL[j] = l; OH[j] = h; } }
static void k_twice(ARGS) { LANES { double l = AL[j] * 2.0, h = AH[j] * 2.0; OL[j] = l; OH[j] = h; } }
/* a product is exactly 0 when a factor is 0; a 0 from two nonzero factors is an underflow, widened */
static inline double DM(double p, double x, double y) { return (p == 0 && (x == 0 || y == 0)) ? 0.0 : DN(p); }
static inline double UM(double p, double x, double y) { return (p == 0 && (x == 0 || y == 0)) ? 0.0 : UP(p); }
static void k_fmin(ARGS) { \
LANES { double l = mn(AL[j], BL[j]), h = mn(AH[j], BH[j]); OL[j] = l; OH[j] = h; } }
static void k_fmax(ARGS) { \
LANES { double l = mx(AL[j], BL[j]), h = mx(AH[j], BH[j]); OL[j] = l; OH[j] = h; } }
static void k_sin(ARGS) { LANES { double l, h; periodic_(1, AL[j], AH[j], &l, &h); OL[j] = l; OH[j] = h; } }
static void k_cos(ARGS) { LANES { double l, h; periodic_(0, AL[j], AH[j], &l, &h); OL[j] = l; OH[j] = h; } }
static void k_constpow(ARGS) { \
LANES { double l, h; constpow_(AL[j], AH[j], c, &l, &h); OL[j] = l; OH[j] = h; } }
static inline double lo2(double a, double b) { return a < b ? a : b; }  /* NaN handled by the caller */
static inline double hi2(double a, double b) { return a > b ? a : b; }
/* mul_ with NaN tested once and exact zeros kept (DM) */
static inline void mulz_(double al, double ah, double bl, double bh, double* l, double* h) {
  double p0 = al * bl, p1 = al * bh, p2 = ah * bl, p3 = ah * bh;
  int bad = (p0 != p0) | (p1 != p1) | (p2 != p2) | (p3 != p3);
  int under = (p0 == 0 && al != 0 && bl != 0) | (p1 == 0 && al != 0 && bh != 0) |
              (p2 == 0 && ah != 0 && bl != 0) | (p3 == 0 && ah != 0 && bh != 0);
  double lo = lo2(lo2(p0, p1), lo2(p2, p3)), hi = hi2(hi2(p0, p1), hi2(p2, p3));
  double lw = (lo == 0 && !under) ? 0.0 : DN(lo), hw = (hi == 0 && !under) ? 0.0 : UP(hi);
  *l = bad ? NAN : lw; *h = bad ? NAN : hw; }
static inline void mulc_(double al, double ah, double c, double* l, double* h) {
  if (c >= 0) { *l = DM(al * c, al, c); *h = UM(ah * c, ah, c); }
  else { *l = DM(ah * c, ah, c); *h = UM(al * c, al, c); } }
/* The four most frequent operations (+, −, ×, ×c: 95 % of a model's tape), VL lanes at a time in GCC's
   vector types where every rounded result is provably what the scalar rule gives: each is finite with
   magnitude at least TINY, so no zero, underflow, NaN or tiny rule applies and UP, DN are the one-ulp steps
   of the bit pattern (VUP, VDN). Any other group of VL lanes, and the last lanes of a block, run the
   scalar rule: bit-identical to it either way, at a quarter of its instructions. */
#if defined(__AVX512F__)
#define VL 8
#else
#define VL 4
#endif
typedef double vd __attribute__((vector_size(8 * VL)));
typedef long long vi __attribute__((vector_size(8 * VL)));
static inline vd LD(const double* p) { vd v; memcpy(&v, p, sizeof v); return v; }
static inline void ST(double* p, vd v) { memcpy(p, &v, sizeof v); }
static inline vi NORMAL(vd x) {  /* TINY <= |x| < inf, lane by lane (false for NaN) */
  vd a = (vd)((vi)x & 0x7fffffffffffffffLL); return (a >= TINY) & (a < INFINITY); }
static inline int ALL(vi m) {
#if defined(__AVX__) && !defined(__AVX512F__)
  return __builtin_ia32_movmskpd256((vd)m) == 0xF;
#else
  long long r = -1; for (int k = 0; k < VL; k++) r &= m[k]; return r != 0;
#endif
}
static inline vd VUP(vd x) { vi s = (vi)(x < 0) | 1; return (vd)((vi)x + s); }  /* NORMAL x: UP(x) */
static inline vd VDN(vd x) { vi s = (vi)(x < 0) | 1; return (vd)((vi)x - s); }  /* NORMAL x: DN(x) */
static inline vd SEL(vi m, vd a, vd b) { return (vd)(((vi)a & m) | ((vi)b & ~m)); }
static inline vd VMIN(vd a, vd b) { return SEL(a < b, a, b); }  /* no NaN: the callers test */
static inline vd VMAX(vd a, vd b) { return SEL(a > b, a, b); }
/* a kernel: VL lanes by VECTOR (which `continue`s when it stored them), else lane k by SCALAR(k) */
#define FAST(name, VECTOR, SCALAR) static void k_##name(ARGS) { int j = 0; \
for (; j + VL <= nb; j += VL) { VECTOR for (int k = j; k < j + VL; k++) { SCALAR(k) } } \
for (; j < nb; j++) { SCALAR(j) } }
#define S_ADD(k) double l, h; add_(AL[k], AH[k], BL[k], BH[k], &l, &h); OL[k] = l; OH[k] = h;
#define S_SUB(k) double l, h; sub_(AL[k], AH[k], BL[k], BH[k], &l, &h); OL[k] = l; OH[k] = h;
#define S_ADDC(k) double l = DZ(AL[k] + c), h = UZ(AH[k] + c); OL[k] = l; OH[k] = h;
#define S_MUL(k) double l, h; mulz_(AL[k], AH[k], BL[k], BH[k], &l, &h); OL[k] = l; OH[k] = h;
#define S_MULC(k) double l, h; mulc_(AL[k], AH[k], c, &l, &h); OL[k] = l; OH[k] = h;
#define V_STORE(l, h) if (ALL(NORMAL(l) & NORMAL(h))) { ST(OL + j, VDN(l)); ST(OH + j, VUP(h)); continue; }
FAST(add, vd l = LD(AL + j) + LD(BL + j); vd h = LD(AH + j) + LD(BH + j); V_STORE(l, h), S_ADD)
FAST(sub, vd l = LD(AL + j) - LD(BH + j); vd h = LD(AH + j) - LD(BL + j); V_STORE(l, h), S_SUB)
FAST(addc, vd l = LD(AL + j) + c; vd h = LD(AH + j) + c; V_STORE(l, h), S_ADDC)
FAST(mulc, vd pl = LD(AL + j) * c; vd ph = LD(AH + j) * c; vi neg = (vi){0} - (long long)(c < 0); \
vd l = SEL(neg, ph, pl); vd h = SEL(neg, pl, ph); V_STORE(l, h), S_MULC)
/* ×: the four products NORMAL (so none is NaN or 0), their min and max rounded outward */
FAST(mul, vd al = LD(AL + j); vd ah = LD(AH + j); vd bl = LD(BL + j); vd bh = LD(BH + j); \
vd p0 = al * bl; vd p1 = al * bh; vd p2 = ah * bl; vd p3 = ah * bh; \
if (ALL(NORMAL(p0) & NORMAL(p1) & NORMAL(p2) & NORMAL(p3))) { \
ST(OL + j, VDN(VMIN(VMIN(p0, p1), VMIN(p2, p3)))); ST(OH + j, VUP(VMAX(VMAX(p0, p1), VMAX(p2, p3)))); \
continue; }, S_MUL)
BFN(div, div_) BFN(pow, pow_) BFN(lt, lt_) BFN(le, le_) BFN(eq, eq_)
BFN(ne, ne_) BFN_SCALAR(and, and_) BFN_SCALAR(or, or_) BFN(ifz, ifz_)
UFN(sq, sq_) UFN(sqrt, sqrt_) UFN(inv, inv_) UFN(tan, tan_) UFN(exp, exp_) UFN(log, log_) \
UFN(fabs, fabs_) UFN(not, not_)
typedef void (*kernel_fn)(ARGS);
static const kernel_fn KERNELS[] = {KERNEL_TABLE};

void run(int n_code, const int* code, const double* cst, int n_slots, int n_boxes,
         const double* const* il, const double* const* ih, const int* ic,
         double* const* ol, double* const* oh, double* work) {
  for (int b0 = 0; b0 < n_boxes; b0 += BLOCK) {
    int nb = n_boxes - b0 < BLOCK ? n_boxes - b0 : BLOCK;
    for (int k = 0; k < n_code; k++) {
      const int op = code[4 * k], o = code[4 * k + 1], a = code[4 * k + 2], b = code[4 * k + 3];
      double* OL = work + (size_t)o * BLOCK; double* OH = work + (size_t)(n_slots + o) * BLOCK;
      const double* AL = work + (size_t)a * BLOCK; const double* AH = work + (size_t)(n_slots + a) * BLOCK;
      if (op == OP_input) {
        if (ic[a] == 1) { const double l = il[a][b], h = ih[a][b]; LANES { OL[j] = l; OH[j] = h; } }
        else { \
const double* l = il[a] + (size_t)b * ic[a] + b0; const double* h = ih[a] + (size_t)b * ic[a] + b0;
               memcpy(OL, l, nb * sizeof(double)); memcpy(OH, h, nb * sizeof(double)); }
      } else if (op == OP_output) {
        double* l = ol[o] + (size_t)b * n_boxes + b0; double* h = oh[o] + (size_t)b * n_boxes + b0;
        LANES { \
int bad = AL[j] != AL[j] || AH[j] != AH[j]; l[j] = bad ? -INFINITY : AL[j]; h[j] = bad ? INFINITY : AH[j]; }
      } else {
        KERNELS[op](nb, cst[k], OL, OH, AL, AH, work + (size_t)b * BLOCK, \
work + (size_t)(n_slots + b) * BLOCK);
      }
    }
  }
}
"""

# enclose.endpoint_upper (see there) over rows × boxes, with the same rounding
ENDPOINT = """
void endpoint_upper(int rows, int n, const double* ga, const double* gb, const double* dl, const double* dh,
                    const double* a, const double* b, double* out) {
  for (int r = 0; r < rows; r++) {
    const double *GA = ga + (size_t)r * n, *GB = gb + (size_t)r * n, *DL = dl + (size_t)r * n, \
*DH = dh + (size_t)r * n;
    double* O = out + (size_t)r * n;
    _Pragma("GCC ivdep") for (int j = 0; j < n; j++) {
      double d_hi = DH[j], neg_lo = -DL[j], w = UP(b[j] - a[j]);
      double num = UP(UP(UP(d_hi * GB[j]) + UP(neg_lo * GA[j])) + UP(UP(d_hi * neg_lo) * w));
      double den_up = UP(d_hi + neg_lo), den_dn = DN(d_hi + neg_lo);  /* both: a loop without branches */
      double crossing = UP(num / (num >= 0 ? den_dn : den_up));
      double v = d_hi <= 0 ? GA[j] : (DL[j] >= 0 ? GB[j] : crossing);
      O[j] = v != v ? INFINITY : v;
    }
  }
}
"""

# enclose.taylor_upper (see there) over rows × boxes, with the same rounding
TAYLOR = r"""
static inline double quadratic_sup(double A, double B, double C, double w) {
  /* every operand computed before the selections, and the selections one at a time, so that the loop has
     no branch and vectorises */
  double w2_up = UP(w * w), w2_dn = DN(w * w), cw = UP(-C * w);
  double at_w = UP(UP(A + UP(B * w)) + UP(0.5 * UP(C * (C < 0 ? w2_dn : w2_up))));
  double vertex = UP(A + UP(UP(B * B) / DN(-2.0 * C)));
  double concave = B >= cw ? at_w : vertex;
  concave = B <= 0 ? A : concave;
  double convex = mx(A, at_w);
  double v = C >= 0 ? convex : concave;
  double finite = (A - A) + (B - B) + (C - C);  /* 0 where A, B and C are finite, else NaN */
  v = v == v ? v : INFINITY;
  return finite == 0 ? v : INFINITY; }
void taylor_upper(int rows, int n, const double* ga, const double* da, const double* gb, const double* db,
                  const double* c, const double* a, const double* b, double* out) {
  for (int r = 0; r < rows; r++) {
    const size_t o = (size_t)r * n;
    const double *GA = ga + o, *DA = da + o, *GB = gb + o, *DB = db + o, *C = c + o;
    double* O = out + o;
    _Pragma("GCC ivdep") for (int j = 0; j < n; j++) {
      double w = UP(b[j] - a[j]);
      double from_a = quadratic_sup(GA[j], DA[j], C[j], w);
      double from_b = quadratic_sup(GB[j], -DB[j], C[j], w);
      O[j] = from_a < from_b ? from_a : from_b;
    }
  }
}
"""

SOURCE = (
    RUNTIME
    + f"#define BLOCK {BLOCK}\n"
    + "".join(f"#define OP_{n} {k}\n" for n, k in CODE.items())
    + "#define KERNEL_TABLE "
    + ", ".join("0" if n in ("input", "output") else f"k_{n}" for n in OPS)
    + "\n"
    + INTERPRETER
    + ENDPOINT
    + TAYLOR
)

_BINARY = {
    ca.OP_ADD: "add",
    ca.OP_SUB: "sub",
    ca.OP_MUL: "mul",
    ca.OP_DIV: "div",
    ca.OP_POW: "pow",
    ca.OP_CONSTPOW: "pow",
    ca.OP_LT: "lt",
    ca.OP_LE: "le",
    ca.OP_EQ: "eq",
    ca.OP_NE: "ne",
    ca.OP_AND: "and",
    ca.OP_OR: "or",
    ca.OP_IF_ELSE_ZERO: "ifz",
    ca.OP_FMIN: "fmin",
    ca.OP_FMAX: "fmax",
}
_UNARY = {
    ca.OP_SQ: "sq",
    ca.OP_SQRT: "sqrt",
    ca.OP_INV: "inv",
    ca.OP_TAN: "tan",
    ca.OP_EXP: "exp",
    ca.OP_LOG: "log",
    ca.OP_FABS: "fabs",
    ca.OP_NOT: "not",
    ca.OP_NEG: "neg",
    ca.OP_TWICE: "twice",
    ca.OP_SIN: "sin",
    ca.OP_COS: "cos",
}
_ASSIGN = getattr(ca, "OP_ASSIGN", None)


def encode(function: ca.Function) -> tuple[np.ndarray, np.ndarray]:
    """`function`'s instruction tape for the interpreter: (code (n, 4) int32: opcode, output, a, b; one
    constant per instruction), with the constant folding of `interval.tape.IntervalTape.of` (×c, +c, ^c)."""
    code, cst, const_in = [], [], {}
    for k in range(function.n_instructions()):
        op = function.instruction_id(k)
        a = function.instruction_input(k)
        o = function.instruction_output(k)
        if op == ca.OP_CONST:
            v = function.instruction_constant(k)
            code.append((CODE["const"], o[0], 0, 0))
            cst.append(v)
            const_in[o[0]] = v
            continue
        c = 0.0
        if op == ca.OP_INPUT:
            row = (CODE["input"], o[0], a[0], a[1])
        elif op == ca.OP_OUTPUT:
            code.append((CODE["output"], o[0], a[0], o[1]))
            cst.append(0.0)
            continue
        elif op == _ASSIGN:
            row = (CODE["copy"], o[0], a[0], 0)
        elif op in _UNARY:
            row = (CODE[_UNARY[op]], o[0], a[0], 0)
        elif op in _BINARY:
            x, y = a[0], a[1]
            if op == ca.OP_CONSTPOW and y in const_in:
                row, c = (CODE["constpow"], o[0], x, 0), const_in[y]
            elif op in (ca.OP_MUL, ca.OP_ADD) and (x in const_in or y in const_in):
                c, other = (const_in[x], y) if x in const_in else (const_in[y], x)
                row = (CODE["mulc" if op == ca.OP_MUL else "addc"], o[0], other, 0)
            else:
                row = (CODE[_BINARY[op]], o[0], x, y)
        else:
            name = next((n for n in dir(ca) if n.startswith("OP_") and getattr(ca, n) == op), op)
            raise UnsupportedOperation(
                f"{function.name()}: operation {name} (instruction {k}) has no rigorous "
                "interval rule in safemotion.interval"
            )
        code.append(row)
        cst.append(c)
        const_in.pop(o[0], None)
    return np.array(code, dtype=np.int32).reshape(-1, 4), np.array(cst, dtype=float)


def _cpu() -> str:
    """What -march=native compiles for (a cache shared by machines must not mix their binaries)."""
    try:
        flags = [line for line in Path("/proc/cpuinfo").read_text().splitlines() if line.startswith("flags")]
        return flags[0] if flags else platform.processor()
    except OSError:
        return platform.machine() + platform.processor()


@lru_cache(maxsize=1)
def _interpreter() -> ctypes.CDLL | None:
    """The compiled interpreter (cached on disk by source hash), or None without a C compiler or when
    compiling fails."""
    compiler = shutil.which(os.environ.get("CC", "gcc")) or shutil.which("cc")
    if compiler is None:
        return None
    digest = hashlib.sha256((SOURCE + " ".join(FLAGS) + _cpu()).encode()).hexdigest()[:20]
    target = cache_dir() / f"interval_interpreter_{digest}.so"  # -march=native: one per kind of CPU
    if target.exists():
        try:
            lib = ctypes.CDLL(str(target))
        except OSError as exc:  # truncated or foreign: rebuilt, said in one line
            warnings.warn(
                f"interval interpreter cache entry {target} could not be loaded ({exc}); rebuilding it",
                CacheWarning,
                stacklevel=2,
            )
            lib = None
    else:
        lib = None
    if lib is None:
        with tempfile.TemporaryDirectory() as tmp:
            src, out = Path(tmp) / "interpreter.c", Path(tmp) / "interpreter.so"
            src.write_text(SOURCE)
            for flags in (FLAGS, PORTABLE):  # ≈ 3 s, once per machine
                result = subprocess.run(
                    [compiler, *flags, str(src), "-o", str(out), "-lm"], capture_output=True, text=True
                )
                if result.returncode == 0:
                    break
            else:
                return None
            with atomic_path(target, 0o777) as partial:
                shutil.copyfile(out, partial)
        lib = ctypes.CDLL(str(target))
    lib.run.restype = lib.endpoint_upper.restype = lib.taylor_upper.restype = None
    return lib


def _bound(kernel: str, rows_arrays: tuple, a, b) -> np.ndarray | None:
    """Run a compiled bound `kernel` over arrays (rows, n) and box ends a, b (n,); None without the
    interpreter (or with SAFEMOTION_INTERVAL=numpy, or shapes it does not take)."""
    library = _interpreter() if os.environ.get("SAFEMOTION_INTERVAL", "native") != "numpy" else None
    if library is None:
        return None
    arrays = [np.ascontiguousarray(v, dtype=float) for v in rows_arrays]
    a, b = np.ascontiguousarray(a, dtype=float), np.ascontiguousarray(b, dtype=float)
    rows, n = arrays[0].shape
    if any(v.shape != (rows, n) for v in arrays) or a.shape != (n,) or b.shape != (n,):
        return None
    out = np.empty((rows, n))
    ptr = ctypes.POINTER(ctypes.c_double)
    getattr(library, kernel)(
        ctypes.c_int(rows), ctypes.c_int(n), *[v.ctypes.data_as(ptr) for v in (*arrays, a, b, out)]
    )
    return out


def endpoint_upper(ga_hi, gb_hi, d_lo, d_hi, a, b) -> np.ndarray | None:
    """`interval.enclose.endpoint_upper` compiled (arrays (rows, n), a and b (n,)), or None without the
    interpreter."""
    return _bound("endpoint_upper", (ga_hi, gb_hi, d_lo, d_hi), a, b)


def taylor_upper(ga_hi, da_hi, gb_hi, db_lo, c_hi, a, b) -> np.ndarray | None:
    """`interval.enclose.taylor_upper` compiled (arrays (rows, n), a and b (n,)), or None without the
    interpreter."""
    return _bound("taylor_upper", (ga_hi, da_hi, gb_hi, db_lo, c_hi), a, b)


class NativeTape:
    """A tape for the compiled interpreter: call(inputs (lo, hi) of shape (nnz, 1 or N)) → outputs (lo, hi)
    (nnz, N)."""

    def __init__(self, function: ca.Function, library: ctypes.CDLL):
        self.function = function
        self._run = library.run
        self.code, self.cst = encode(function)
        self.n_slots = max(function.sz_w(), 1)

    def __call__(
        self, rows: list[tuple[np.ndarray, np.ndarray]], n_boxes: int
    ) -> list[tuple[np.ndarray, np.ndarray]]:
        f = self.function
        ins = [
            (np.ascontiguousarray(lo, dtype=float), np.ascontiguousarray(hi, dtype=float)) for lo, hi in rows
        ]
        outs = [
            (np.empty((f.nnz_out(i), n_boxes)), np.empty((f.nnz_out(i), n_boxes))) for i in range(f.n_out())
        ]
        work = np.empty(2 * self.n_slots * BLOCK)
        ptr = ctypes.POINTER(ctypes.c_double)
        il = (ptr * len(ins))(*[lo.ctypes.data_as(ptr) for lo, _ in ins])
        ih = (ptr * len(ins))(*[hi.ctypes.data_as(ptr) for _, hi in ins])
        ic = (ctypes.c_int * len(ins))(*[lo.shape[1] for lo, _ in ins])
        ol = (ptr * len(outs))(*[lo.ctypes.data_as(ptr) for lo, _ in outs])
        oh = (ptr * len(outs))(*[hi.ctypes.data_as(ptr) for _, hi in outs])
        self._run(
            ctypes.c_int(len(self.code)),
            self.code.ctypes.data_as(ctypes.POINTER(ctypes.c_int)),
            self.cst.ctypes.data_as(ptr),
            ctypes.c_int(self.n_slots),
            ctypes.c_int(n_boxes),
            il,
            ih,
            ic,
            ol,
            oh,
            work.ctypes.data_as(ptr),
        )
        return outs


def native_tape(function: ca.Function) -> NativeTape | None:
    """`function`'s tape for the compiled interpreter, or None without a C compiler (the caller then walks
    the tape in NumPy)."""
    library = _interpreter()
    return None if library is None else NativeTape(function, library)
