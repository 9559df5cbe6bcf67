"""Crocoddyl's solver output → a walk document (`safemotion.plan/1`).

Input: the JSON written by `benchmarks/compare/crocoddyl_walk.py` in Crocoddyl's own environment — the
knots' times `t` (s), states `xs` (free flyer then joints, as Pinocchio's q, then v), the contact frames
of each running knot `contacts`, the soles' world placements at every knot `soles` (position, rotation
row-major), the joint names and their index in q, the impulses (the knot of each touch-down), and the
robot it planned for (`robot`, a description). Phases are the runs of knots with one contact set; each
phase's splines are the C² cubic through its knots' joint angles (`interop.splines`), with one of two end
conditions:
- "not-a-knot" (default: scipy's, what fitting cubic splines through each phase's knots gives): the phase
  is its knots' alone; q continues between phases (join 0), q̇ and q̈ need not;
- "central": at both ends the knots' central difference of q — Crocoddyl's semi-implicit Euler step makes
  its v_k a backward difference, so the mean of two consecutive v is the smooth curve's velocity at the
  knot; q and q̇ then continue between phases (join 1) except at an impulse, where each side takes its
  one-sided difference and q̇ jumps as Crocoddyl's does (join 0).
Either is an interpolation of a discrete solution: the verdict is the interpolated motion's.
Each phase's soles are placed at their (x, y, yaw) at the phase's first knot — on the floor, z = 0, as
the schedule means it: a sole Crocoddyl holds above the floor shows up in the verification.
"""

from __future__ import annotations

import numpy as np

from safemotion.errors import InvalidInput
from safemotion.interop.splines import phase_spline, phases_document, yaw_of


def contact_schedule(d: dict) -> list[dict]:
    """Phases: maximal runs of knots with the same contact set, each sole's pose at the run's first knot."""
    t, contacts, soles = d["t"], d["contacts"], d["soles"]
    phases, start = [], 0
    for k in range(1, len(contacts) + 1):
        if k == len(contacts) or contacts[k] != contacts[start]:
            poses = {}
            for foot in contacts[start]:
                p = soles[foot][start]
                poses[foot] = {"x": p[0], "y": p[1], "yaw": yaw_of(p[3:12])}
            phases.append({"t0": t[start], "t1": t[k], "contacts": poses})
            start = k
    return phases


def _knot(t: list, time: float) -> int:
    return min(range(len(t)), key=lambda k: abs(t[k] - time))


def _velocity(t: np.ndarray, q: np.ndarray, k: int, impulse: bool, side: int) -> np.ndarray:
    """q̇ at knot k (module docstring): central difference, one-sided (towards `side`) at an impulse or an
    end of the walk."""
    lo = k if (impulse and side > 0) or k == 0 else k - 1
    hi = k if (impulse and side < 0) or k == len(t) - 1 else k + 1
    return (q[hi] - q[lo]) / (t[hi] - t[lo])


ENDS = ("not-a-knot", "central")


def from_crocoddyl(d: dict, robot=None, phases: int | None = None, ends: str = "not-a-knot") -> dict:
    """The walk document of Crocoddyl output `d` (module docstring) for `robot` (default: the robot the output
    names, else the bundled Talos); `phases`: keep the first ones only; `ends`: one of `ENDS`."""
    if ends not in ENDS:
        raise InvalidInput(f"spline ends must be one of {', '.join(ENDS)}, got {ends!r}")
    robot = robot if robot is not None else d.get("robot", "talos")
    try:
        joints, index = d["joints"], d["q_index"]
        xs = np.asarray(d["xs"], float)
        q = xs[:, [index[j] for j in joints]]
        impulses = {int(i["knot"]) for i in d["impulses"]}
        schedule = contact_schedule(d)
    except (KeyError, IndexError, TypeError, ValueError) as exc:
        raise InvalidInput(f"Crocoddyl output: missing or malformed field ({exc})") from None
    schedule = schedule[:phases] if phases is not None else schedule
    t = np.asarray(d["t"], float)
    pieces, joins = [], []
    for ph in schedule:
        a, b = _knot(d["t"], ph["t0"]), _knot(d["t"], ph["t1"])
        if ends == "central":
            v0, v1 = _velocity(t, q, a, a in impulses, +1), _velocity(t, q, b, b in impulses, -1)
        else:
            v0 = v1 = None
        pieces.append(phase_spline(t[a : b + 1], q[a : b + 1], v0, v1))
        joins.append(0 if a in impulses or ends != "central" else 1)
    source = {
        "planner": "crocoddyl",
        "what": d.get("source"),
        "knots": len(d["t"]),
        "speed": d.get("speed", 1.0),
    }
    return phases_document(robot, joints, pieces, schedule, source, joins)


def trimmed(d: dict, first: int, last: int) -> dict:
    """Crocoddyl output `d` cut to its contact phases first … last (small test data; times kept)."""
    schedule = contact_schedule(d)
    a, b = _knot(d["t"], schedule[first]["t0"]), _knot(d["t"], schedule[last]["t1"])
    out = {k: v for k, v in d.items() if k not in ("t", "xs", "us", "a", "contacts", "soles", "impulses")}
    out.update(
        t=d["t"][a : b + 1],
        xs=d["xs"][a : b + 1],
        us=d["us"][a:b],
        a=d["a"][a:b],
        contacts=d["contacts"][a:b],
        soles={f: p[a : b + 1] for f, p in d["soles"].items()},
        impulses=[{**i, "knot": i["knot"] - a} for i in d["impulses"] if a <= i["knot"] <= b],
    )
    return out


def main(argv=None) -> int:
    """python -m safemotion.interop.crocoddyl RAW.json WALK.json [PHASES]: the walk document of
    `benchmarks/compare/crocoddyl_walk.py`'s output (its first PHASES phases; not-a-knot ends)."""
    import json
    import sys

    from safemotion.io import write_document

    args = sys.argv[1:] if argv is None else argv
    if len(args) not in (2, 3):
        print(main.__doc__)
        return 2
    with open(args[0]) as f:
        raw = json.load(f)
    doc = from_crocoddyl(raw, phases=int(args[2]) if len(args) == 3 else None)
    write_document(args[1], "plan", doc)
    print(f"{len(doc['phases'])} phases written to {args[1]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
