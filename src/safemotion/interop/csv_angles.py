"""A CSV of joint angles at a rate, and a contact schedule → a walk document (`safemotion.plan/1`).

The CSV's header names the joints (every leg joint of the robot; other columns refused); row i is
t = i / rate (s), angles in rad. The samples become one C² spline cut at the schedule's phases
(`interop.splines`; not-a-knot ends, or at rest with `rest=True`).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from safemotion.errors import InvalidInput
from safemotion.interop.splines import phases_document, restriction, whole_spline


def read_angles(path: str | Path) -> tuple[list[str], np.ndarray]:
    """(joint names, angles (N, joints)) of a CSV file (module docstring)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if len(rows) < 2:
        raise InvalidInput(f"{path}: expected a header of joint names and rows of angles")
    names = [h.strip() for h in rows[0]]
    values = []
    for i, row in enumerate(rows[1:], start=2):
        if len(row) != len(names):
            raise InvalidInput(f"{path} line {i}: {len(row)} values for {len(names)} joints")
        try:
            numbers = [float(x) for x in row]
        except ValueError:
            raise InvalidInput(f"{path} line {i}: expected numbers (rad), got {row!r:.80}") from None
        if not all(math.isfinite(x) for x in numbers):
            raise InvalidInput(f"{path} line {i}: NaN or infinite angle in {row!r:.80}")
        values.append(numbers)
    return names, np.array(values)


def from_csv(path: str | Path, rate: float, schedule: list[dict], robot, rest: bool = False) -> dict:
    """The walk document of the angles in `path` sampled at `rate` (Hz) and `schedule` ([{"t0", "t1",
    "contacts"}, …], as the document's phases)."""
    if not (isinstance(rate, (int, float)) and math.isfinite(rate) and rate > 0):
        raise InvalidInput(f"rate must be a positive number of samples per second, got {rate!r}")
    names, q = read_angles(path)
    t = np.arange(len(q)) / rate
    zero = np.zeros(len(names)) if rest else None
    spline = whole_spline(t, q, zero, zero)
    end = float(t[-1])
    for i, ph in enumerate(schedule):
        if not (0 <= ph["t0"] < ph["t1"] <= end + 1e-9):
            raise InvalidInput(
                f"schedule phase {i}: [{ph['t0']}, {ph['t1']}] s is not inside the CSV's [0, {end}] s"
            )
    source = {"planner": "csv", "file": str(path), "rate_hz": rate, "samples": len(q)}
    pieces = [restriction(spline, ph["t0"], ph["t1"]) for ph in schedule]
    return phases_document(robot, names, pieces, schedule, source)


def main(argv=None) -> int:
    """python -m safemotion.interop.csv_angles ANGLES.csv RATE_HZ SCHEDULE.json ROBOT WALK.json [--rest]:
    the walk document of the angles (a header of joint names, rows at RATE_HZ) and the schedule (a JSON list
    of phases {"t0", "t1", "contacts"}) for ROBOT (a bundled name or a URDF path)."""
    import json
    import sys

    from safemotion.io import write_document

    args = sys.argv[1:] if argv is None else list(argv)
    rest = "--rest" in args
    args = [a for a in args if a != "--rest"]
    if len(args) != 5:
        print(main.__doc__)
        return 2
    try:
        rate = float(args[1])
    except ValueError:
        raise InvalidInput(f"rate must be a number of samples per second, got {args[1]!r}") from None
    with open(args[2]) as f:
        schedule = json.load(f)
    if not isinstance(schedule, list) or not all(isinstance(p, dict) for p in schedule):
        raise InvalidInput(f'{args[2]}: expected a JSON list of phases {{"t0", "t1", "contacts"}}')
    doc = from_csv(args[0], rate, schedule, args[3], rest=rest)
    write_document(args[4], "plan", doc)
    print(f"{len(doc['phases'])} phases written to {args[4]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
