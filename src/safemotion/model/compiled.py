"""Compile a CasADi Function to C once and reuse the shared library (cached on disk by content hash)."""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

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
    if target.exists():
        try:
            return ca.external(name, str(target))
        except RuntimeError as exc:  # truncated or foreign: rebuilt, said in one line
            warnings.warn(
                f"compiled model cache entry {target} could not be loaded ({str(exc).splitlines()[0]}); "
                "rebuilding it",
                CacheWarning,
                stacklevel=2,
            )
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
