"""Replay every certified step of a step library in MuJoCo (its robot's own model) and print a Markdown table:
fall (and the base's largest tilt and drop from its start: fallen beyond 20° or 3 cm × the leg ratio), each
sole's slip while loaded (≥ 5 % of the weight) and at any load, yaw, the landing's miss, peak torque demand /
limit. `python tools/replay_library.py FOLDER [> table.md]`; exit 1 if a step breaks the
issue-27 bounds (no fall, slip ≤ 1 mm loaded, landing ≤ 10 mm and 3°, demand ≤ 1.0)."""

from __future__ import annotations

import platform
import sys
import time

from safemotion.library.store import Library
from safemotion.simulate.replay import Controller, Replay


def main(folder: str) -> int:
    lib, robot = Library.open(folder)
    replay, bad = Replay(robot), []
    gains = Controller().for_robot(robot, replay.workspace)
    print(
        f"Library `{folder}` ({robot.name}, model {lib.index.get('model_hash')}); MuJoCo, 0.1 ms steps, "
        f"joint PD kp {gains.kp:.6g} N·m/rad, kd {gains.kd:.6g} N·m·s/rad (the default: HOAP-3's 100 and 2 "
        f"scaled to the robot, `simulate.replay.scaled_gains`), torques clipped; "
        f"{platform.processor() or platform.machine()}\n"
    )
    print(
        "| step | fell | base tilt (°) / drop (mm) | support slip loaded / any (mm) "
        "| placed slip loaded / any (mm) | yaw max (°) | landing (mm, °) | demand / limit | wall s |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for name in sorted(n for n, e in lib.steps.items() if e.get("certified")):
        start = time.perf_counter()
        sim = replay.run([lib.motion(name, "swing"), lib.motion(name, "transfer")], gains)
        yaw = max(sim.support_yaw_max_deg, sim.placed_yaw_max_deg)
        print(
            f"| {name} | {'**yes**' if sim.fell else 'no'} | {sim.base_tilt_max_deg:.2f} / "
            f"{sim.base_drop_max_mm:.1f} | {sim.support_slip_loaded_max_mm:.3f} / "
            f"{sim.support_slip_max_mm:.3f} | {sim.placed_slip_loaded_max_mm:.3f} / "
            f"{sim.placed_slip_max_mm:.3f} "
            f"| {yaw:.3f} | {sim.landing_error_mm:.3f}, {sim.landing_yaw_error_deg:.3f} "
            f"| {sim.torque_ratio_max:.3f} | {time.perf_counter() - start:.1f} |",
            flush=True,
        )
        if (
            sim.fell
            or max(sim.support_slip_loaded_max_mm, sim.placed_slip_loaded_max_mm) > 1.0
            or sim.landing_error_mm > 10.0
            or sim.landing_yaw_error_deg > 3.0
            or sim.torque_ratio_max > 1.0
        ):
            bad.append(name)
    print(
        f"\n{len(lib.steps) - len(bad)}/{len(lib.steps)} steps within the bounds"
        + (f"; not: {bad}" if bad else "")
    )
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
