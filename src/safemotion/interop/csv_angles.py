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
