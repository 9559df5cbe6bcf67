"""Compile a CasADi Function to C once and reuse the shared library (cached on disk by content hash)."""

from __future__ import annotations

import fcntl
import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import casadi as ca

from safemotion.atomic import atomic_path
from safemotion.errors import CacheWarning

FLAGS = ("-O1", "-shared", "-fPIC")
STEPS = "cse"  # what is done to the Function before code generation (part of the cache key)


def cache_dir() -> Path:
    """Where compiled models live: $SAFEMOTION_CACHE, else ~/.cache/safemotion."""
    return Path(os.environ.get("SAFEMOTION_CACHE", Path.home() / ".cache" / "safemotion"))


def compiled(function: ca.Function) -> ca.Function:
    """The same Function as native code; falls back (with a warning) to CasADi's VM without a C compiler."""
    compiler = shutil.which(os.environ.get("CC", "gcc")) or shutil.which("cc")
    if compiler is None:
        warnings.warn(
            "no C compiler found: model evaluation runs in CasADi's virtual machine (slower)", stacklevel=2
        )
        return function
    key = function.serialize().encode() + " ".join((*FLAGS, STEPS)).encode()
    digest = hashlib.sha256(key).hexdigest()[:20]
    name = function.name()
    target = cache_dir() / f"{name}_{digest}.so"
    existed = target.exists()
    loaded = _load(name, target) if existed else None
    if loaded is not None:
        return loaded
    with _compiling(target):  # another process compiling the same entry: wait for it, then load its file
        loaded = None if existed else _load(name, target)
        return loaded if loaded is not None else _compile(function, name, target, compiler)


def _load(name: str, target: Path) -> ca.Function | None:
    """The cached entry, or None if there is none or it cannot be loaded (then said in one line)."""
    if not target.exists():
        return None
    try:
        return ca.external(name, str(target))
    except RuntimeError as exc:  # truncated or foreign: rebuilt
        warnings.warn(
            f"compiled model cache entry {target} could not be loaded ({str(exc).splitlines()[0]}); "
            "rebuilding it",
            CacheWarning,
            stacklevel=3,
        )
        return None


@contextmanager
def _compiling(target: Path) -> Iterator[None]:
    """Hold `target`'s compile lock (fcntl on a `.lock` file beside it, released by the kernel if the holder
    dies): two processes needing one model compile it once (a library build's workers, a test's)."""
    target.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(target.with_suffix(".lock"), os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


def _compile(function: ca.Function, name: str, target: Path, compiler: str) -> ca.Function:
    """Generate C for `function`, compile it and store it atomically at `target`; CasADi's VM on failure."""
    with tempfile.TemporaryDirectory() as tmp:
        gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        gen.add(_merged(function))
        gen.generate(tmp + os.sep)
        out = Path(tmp) / f"{name}.so"
        result = subprocess.run(
            [compiler, *FLAGS, str(Path(tmp) / f"{name}.c"), "-o", str(out), "-lm"],
            capture_output=True,
            text=True,
        )
        if result.returncode != 0:
            warnings.warn(f"compiling {name} failed, using CasADi's VM: {result.stderr[-500:]}", stacklevel=2)
            return function
        with atomic_path(target, 0o777) as partial:  # concurrent processes never load a half-written file
            shutil.copyfile(out, partial)
    return ca.external(name, str(target))


def _merged(function: ca.Function) -> ca.Function:
    """An SX Function with its structurally equal subexpressions merged (`ca.cse`): the same operations on
    the same values, so the same results bit for bit, in less code (a double-support Hessian: 272k → 238k
    instructions, about half the compile time). Other Functions as they are."""
    if not function.is_a("SXFunction"):
        return function
    inputs = function.sx_in()
    outputs = ca.cse(function.call(inputs))  # all at once: what the outputs share stays shared
    return ca.Function(function.name(), inputs, outputs, function.name_in(), function.name_out())
