"""One BLAS thread while IPOPT runs (`single_threaded`).

Our planning problems are small (≤ ~100 variables, ≤ ~1000 rows): every BLAS call in them (MUMPS's dense
fronts in CasADi's OpenBLAS, NumPy's `eigh` and products in the Python callbacks) is far too small for
threads to pay, and OpenBLAS's idle threads spin (sched_yield) against IPOPT's own thread and against
other processes. Measured on the 2-core VM under load: NumPy's `eigh` of a 61 × 61 matrix 5.4 ms with its
threads, 0.25 ms with one; the G1 minimum-time step's plan 4.2-5.0 s CPU with them, 2.0-2.3 s with one
(the same iterations).

The thread count is process-wide: it is set to 1 on entry and restored on exit (a host program's other
threads calling BLAS meanwhile also get one thread). Libraries are found among the ones loaded (Linux:
/proc/self/maps); where there are none, or no such file, nothing is changed.
"""

from __future__ import annotations

import ctypes
from contextlib import contextmanager
from functools import cache
from pathlib import Path
from typing import Callable, Iterator

import casadi as ca

# (get, set) of OpenBLAS's thread count: NumPy's wheels (64-bit integer, prefixed symbols), CasADi's and
# a plain OpenBLAS
_ENTRY_POINTS = (
    ("scipy_openblas_get_num_threads64_", "scipy_openblas_set_num_threads64_"),
    ("openblas_get_num_threads64_", "openblas_set_num_threads64_"),
    ("openblas_get_num_threads", "openblas_set_num_threads"),
)


@cache
def _thread_controls() -> tuple[tuple[Callable[[], int], Callable[[int], None]], ...]:
    """(get, set) of each OpenBLAS loaded in this process (CasADi's IPOPT plugin loaded first: its
    linear solver's OpenBLAS comes with it)."""
    ca.load_nlpsol("ipopt")
    maps = Path("/proc/self/maps")
    try:
        paths = {line.split()[-1] for line in maps.read_text().splitlines() if "openblas" in line.lower()}
    except OSError:
        return ()
    out = []
    for path in sorted(p for p in paths if p.startswith("/")):
        try:
            lib = ctypes.CDLL(path)  # already loaded: the same handle
        except OSError:
            continue
        for get, put in _ENTRY_POINTS:
            if hasattr(lib, get) and hasattr(lib, put):
                out.append((getattr(lib, get), getattr(lib, put)))
                break
    for get, put in out:
        get.restype, get.argtypes = ctypes.c_int, []
        put.restype, put.argtypes = None, [ctypes.c_int]
    return tuple(out)


@contextmanager
def single_threaded() -> Iterator[None]:
    """Every loaded OpenBLAS on one thread inside the block, its thread count restored after."""
    controls = _thread_controls()
    before = [get() for get, _ in controls]
    for _, put in controls:
        put(1)
    try:
        yield
    finally:
        for (_, put), n in zip(controls, before):
            put(n)
