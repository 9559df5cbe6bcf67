"""Chains of motions that hand over their speed (issue 28): the exact state at a motion's ends, and the check
that consecutive motions join with the same q, q̇ and q̈.

The states are computed in exact rationals from each motion's parametrisation (the doubles of its file), so
a join is either exact or refused: two motions whose joining free ends share their three control points and
their knot spacing join exactly (`trajectory.bspline`); anything else — another posture, speed or
acceleration by any amount, one joint left out — is refused, naming the pair, the joint and the quantity.
Joints are matched by name, so a chain may change its support foot at a join (q is the robot's joint
angles, whichever foot it stands on).
"""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path
from typing import Sequence

from safemotion.errors import InvalidInput
from safemotion.trajectory.motion import Motion

QUANTITIES = ("q", "dq", "ddq")  # rad, rad/s, rad/s²


def end_state(motion: Motion, side: str) -> dict[str, tuple[Fraction, Fraction, Fraction]]:
    """Exact (q, q̇, q̈) of every joint (by name) at t = 0 (`side` "start") or t = T ("end")."""
    return dict(zip(motion.joints, motion.trajectory.exact_end_state(side)))


def join_error(left: Motion, right: Motion) -> str | None:
    """None when `right` starts in exactly the state `left` ends in; else what differs, in words."""
    a, b = end_state(left, "end"), end_state(right, "start")
    if set(a) != set(b):
        return f"they move other joints ({sorted(set(a) ^ set(b))} in only one of them)"
    for name in left.joints:
        for quantity, x, y in zip(QUANTITIES, a[name], b[name]):
            if x != y:
                return (
                    f"{quantity} of {name!r} jumps from {float(x):.9g} to {float(y):.9g} "
                    f"(by {float(y - x):.3g})"
                )
    return None


def check_chain(motions: Sequence[tuple[str, Motion]]) -> None:
    """Refuse (InvalidInput, naming the pair) a chain of (name, motion) whose consecutive motions do not
    join with the same q, q̇ and q̈ exactly."""
    for (name_a, a), (name_b, b) in zip(motions, motions[1:]):
        error = join_error(a, b)
        if error is not None:
            raise InvalidInput(f"{name_b} does not start where {name_a} ends: {error}")


def check_chain_files(paths: Sequence[str | Path]) -> list[tuple[str, Motion]]:
    """The safemotion motion files `paths` in order, as (file name, motion), once every join is checked
    (`check_chain`); a file of any other kind, or a portable-splines-only file, is refused by name."""
    from safemotion.io import read_document

    motions = []
    for path in paths:
        data = read_document(path, "motion")
        if "parametrisation" not in data:
            raise InvalidInput(
                f"{path}: a chain is checked on safemotion motion files (with 'parametrisation'); this one "
                "has portable splines only"
            )
        motions.append((Path(path).name, Motion.from_dict(data)))
    check_chain(motions)
    return motions
