"""One BLAS thread while IPOPT runs (`single_threaded`).

Our planning problems are small (≤ ~100 variables, ≤ ~1000 rows): every BLAS call in them (MUMPS's dense
fronts in CasADi's OpenBLAS, NumPy's `eigh` and products in the Python callbacks) is far too small for
threads to pay, and OpenBLAS's idle threads spin (sched_yield) against IPOPT's own thread and against
other processes. Measured on the 2-core VM, load average ≈ 3: NumPy's `eigh` of a 61 × 61 matrix 5.4 ms
with its threads, 0.25 ms with one; the G1 minimum-time step's exchange plan 2.6-5.0 s of CPU with them,
2.0-2.3 s with one (151 iterations either way).

The thread count is process-wide: 1 inside the blocks, restored when the last open one leaves (a host
program's other threads calling BLAS meanwhile also get one thread). The libraries are found among those
loaded (Linux: /proc/self/maps); where there are none, or no such file, nothing is changed.
"""

from __future__ import annotations

import ctypes
import threading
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


_lock = threading.Lock()
_state = {"depth": 0, "before": []}  # blocks open (in any thread), the thread counts on the first's entry


@contextmanager
def single_threaded() -> Iterator[None]:
    """Every loaded OpenBLAS on one thread inside the block; the counts found when the first of the blocks
    open in this process (in any of its threads) was entered are restored when the last one leaves."""
    controls = _thread_controls()
    with _lock:
        if _state["depth"] == 0:
            _state["before"] = [get() for get, _ in controls]
            for _, put in controls:
                put(1)
        _state["depth"] += 1
    try:
        yield
    finally:
        with _lock:
            _state["depth"] -= 1
            if _state["depth"] == 0:
                for (_, put), n in zip(controls, _state["before"]):
                    put(n)
