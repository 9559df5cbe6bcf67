"""Errors raised by safemotion: one base class, one subclass per kind of failure, data attached."""

from __future__ import annotations


class SafeMotionError(Exception):
    """Base class of every error safemotion raises on purpose."""


class InvalidInput(SafeMotionError, ValueError):
    """A value given by the caller is malformed (NaN, wrong shape, out of range)."""


class UnknownJoint(InvalidInput):
    def __init__(self, name: str, known: list[str]):
        self.name, self.known = name, known
        super().__init__(f"unknown joint {name!r}; the model has: {', '.join(known)}")


class UnknownFrame(InvalidInput):
    def __init__(self, name: str, known: list[str]):
        self.name, self.known = name, known
        shown = ", ".join(known[:40]) + (" …" if len(known) > 40 else "")
        super().__init__(f"unknown frame {name!r}; the model has: {shown}")


class InvalidModel(InvalidInput):
    """A robot description cannot be used (malformed URDF, unsupported joint type, missing sole)."""


class UnsupportedOperation(SafeMotionError):
    """The interval evaluator met a CasADi operation it has no rigorous rule for."""


class InfeasibleTask(SafeMotionError):
    """A task cannot be satisfied (proven or reported by the solver; `iterations`: the solver's)."""

    def __init__(self, message: str, iterations: int | None = None):
        super().__init__(message)
        self.iterations = iterations


class SolverFailed(SafeMotionError):
    """The NLP solver stopped without a solution (iteration limit, NaN, restoration failure).

    `x` holds the last iterate when there is one (for diagnosis only: it is not a result)."""

    def __init__(self, message: str, x=None, iterations: int | None = None, seconds: float | None = None):
        super().__init__(message)
        self.x, self.iterations, self.seconds = x, iterations, seconds


class CacheWarning(UserWarning):
    """A cache entry (compiled model, cost-to-go table) could not be loaded and was rebuilt."""
