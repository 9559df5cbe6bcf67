"""Checked scalar inputs of a robot description: numbers and foot names."""

from __future__ import annotations

import math

import numpy as np

from safemotion.errors import InvalidInput

FEET = ("right", "left")


def number(value, what: str, *, positive: bool = False, error: type[InvalidInput] = InvalidInput) -> float:
    """`value` as a float if it is a finite JSON/Python number (not a bool, not a string), else `error`
    naming `what`, the value and what was expected."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise error(f"{what} must be a number, got {value!r} ({type(value).__name__})")
    try:
        v = float(value)
    except OverflowError:
        v = math.inf
    if not math.isfinite(v) or (positive and v <= 0):
        raise error(f"{what} must be a finite number{' > 0' if positive else ''}, got {value!r}")
    return v


def check_foot(foot: str) -> str:
    if foot not in FEET:
        raise InvalidInput(f"foot must be 'right' or 'left', got {foot!r}")
    return foot
