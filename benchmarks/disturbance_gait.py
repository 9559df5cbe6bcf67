"""What HOAP-3's continuous gait survives (issue 28 item 5): its shipped walk (start, 6 steps without
stopping, stop; examples/gait_hoap3) replayed open loop in MuJoCo under a push on the pelvis of increasing
impulse at mid-swing of the third step (forward, sideways, backward), a floor friction of 0.35, and every
body 5 % heavier than planned (the feed-forward torques stay the nominal robot's).

    python benchmarks/disturbance_gait.py        (≈ 2 min; writes benchmarks/results/disturbance_gait.md)

"Loaded" slip: while the sole carries ≥ 5 % of the weight, world frame; landings against their planned world
poses."""

from __future__ import annotations

import platform
from pathlib import Path

from _results import write_result

import safemotion as sm
from safemotion.library.gait import gait_walk, load_gait
from safemotion.simulate.mjcf import PhysicsOptions
from safemotion.simulate.replay import Push, Replay

FOLDER = Path(__file__).resolve().parent.parent / "examples" / "gait_hoap3"
IMPULSES_NS = (0.25, 0.5, 1.0, 2.0)
DIRECTIONS = {"forward": 0.0, "sideways (+y)": 90.0, "backward": 180.0}


def row(case: str, sim) -> str:
    landings = [x["error_mm"] for x in sim.landings] or [float("nan")]
    return (
        f"| {case} | {'**yes**' if sim.fell else 'no'} | {sim.loaded_slip_max_mm:.2f} | "
        f"{sim.loaded_yaw_max_deg:.2f} | {max(landings):.1f} | {sim.torque_ratio_max:.2f} | "
        f"{100 * sim.saturated_fraction:.1f} |"
    )


def main() -> str:
    robot = sm.load_robot("hoap3")
    gait = load_gait(robot, FOLDER)
    walk = gait_walk(robot, gait, 3)
    mid_swing = gait["start"].duration + gait["swing"].duration + gait["transfer"].duration + 0.5 * (
        gait["swing"].duration
    )  # the third step: the mirrored swing, on the left foot
    lines = [
        f"HOAP-3's gait (examples/gait_hoap3), start + 6 steps + stop, open loop; MuJoCo 0.1 ms, torques "
        f"clipped; push on the pelvis for 10 ms at t = {mid_swing:.2f} s (mid-swing, step 3); "
        f"{platform.machine()}",
        "",
        "| case | fell | loaded slip max (mm) | loaded yaw max (°) | worst landing (mm) | demand / limit "
        "| saturated (% of steps) |",
        "|---|---|---|---|---|---|---|",
    ]
    nominal = Replay(robot)
    lines.append(row("nominal", nominal.run(walk)))
    for name, angle in DIRECTIONS.items():
        for impulse in IMPULSES_NS:
            sim = nominal.run(walk, push=Push(mid_swing, impulse, angle))
            lines.append(row(f"push {impulse:g} N·s {name}", sim))
            print(lines[-1], flush=True)
    slippery = Replay(robot, PhysicsOptions(mu_scale=0.35 / robot.mu))
    lines.append(row("floor friction 0.35", slippery.run(walk)))
    heavy = Replay(robot)
    heavy.model.body_mass[:] *= 1.05
    heavy.model.body_inertia[:] *= 1.05
    lines.append(row("+5 % mass (every body)", heavy.run(walk)))
    return write_result("disturbance_gait", "\n".join(lines))


if __name__ == "__main__":
    print(main())
