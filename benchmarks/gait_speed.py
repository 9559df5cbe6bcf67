"""How fast HOAP-3's continuous gait can go (issue 28 item 4): one cycle — the swing planned first
(`tasks.gait.gait_swing_task`), then the transfer from its end to the mirror of its start — for step lengths
and transfer durations, knot spacing 60 ms, swing 0.36 s. Speed = length / (T_swing + T_transfer): each step
moves the swing sole 2·length and the body `length`.

    python benchmarks/gait_speed.py        (≈ 6 min; writes benchmarks/results/gait_speed.md)
"""

from __future__ import annotations

import platform
import time

from _results import write_result

import safemotion as sm
from safemotion.errors import SafeMotionError
from safemotion.plan import methods
from safemotion.plan.problem import Problem
from safemotion.tasks.gait import gait_swing_task, gait_transfer_task

H = 0.06  # s, knot spacing
SWING_SPANS = 6
CASES = [(0.05, 12), (0.05, 8), (0.05, 6), (0.05, 4), (0.08, 8), (0.10, 8), (0.12, 8), (0.125, 8), (0.13, 8)]


def planned(robot, task) -> tuple[object, str, float]:
    """(motion or None, outcome, wall s) of planning `task` by exchange."""
    start = time.perf_counter()
    try:
        motion = methods.exchange(Problem.build(robot, task)).motion
        return motion, ("certified" if motion.certified else "not certified"), time.perf_counter() - start
    except SafeMotionError as exc:
        return None, type(exc).__name__, time.perf_counter() - start


def main() -> str:
    robot = sm.load_robot("hoap3")
    lines = [
        f"HOAP-3 gait cycle, swing {SWING_SPANS * H:.2f} s then transfer, h = {H * 1000:.0f} ms; exchange "
        f"method, full contact model; {platform.machine()}, 2 cores",
        "",
        "| step length L (m) | transfer (s) | speed (m/s) | swing | transfer | plan s (swing + transfer) |",
        "|---|---|---|---|---|---|",
    ]
    for length, spans in CASES:
        task = gait_swing_task(robot, SWING_SPANS * H, SWING_SPANS, length=length)
        swing, s_out, s_time = planned(robot, task)
        d_out, d_time = "—", 0.0
        if swing is not None:
            _, d_out, d_time = planned(robot, gait_transfer_task(robot, swing, spans * H, spans))
        speed = length / (SWING_SPANS * H + spans * H)
        lines.append(
            f"| {length:g} | {spans * H:.2f} | {speed:.3f} | {s_out} | {d_out} "
            f"| {s_time:.0f} + {d_time:.0f} |"
        )
        print(lines[-1], flush=True)
    return write_result("gait_speed", "\n".join(lines))


if __name__ == "__main__":
    print(main())
