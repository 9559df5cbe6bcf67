"""What the contact model and the torque headroom change, and what physics says about it.

Run: python benchmarks/bench_contact.py [--quick]
The HOAP-3 step (minimum time, then minimum energy) planned by the exchange method under the thesis's
contact rows and under the full contact wrench cone, at torque headroom 0/5/10/20 % (CoP inset 5 mm with the
cone), each certified, then certified under the cone with no headroom (does the model the motion was not
planned with accept it?), then replayed in MuJoCo with torques clipped at the limits (1 s hold).
Then the default motion's replay under other controller gains, timesteps and contact parameters.
Writes benchmarks/results/contact.md.
"""

from __future__ import annotations

import sys
import time

from _results import write_result

import safemotion as sm
from safemotion.certify.certificate import certify
from safemotion.certify.constraints import CONE_KINDS, TASK_KINDS, Safety
from safemotion.plan.methods import exchange
from safemotion.plan.problem import Problem
from safemotion.simulate.mjcf import PhysicsOptions
from safemotion.simulate.replay import Controller, Replay
from safemotion.tasks.step import step_task

HEADROOMS = (0.0, 0.05, 0.10, 0.20)


def sim_cells(s) -> str:
    return (
        f"{'**fell**' if s.fell else 'up'} | {s.support_yaw_max_deg:.3f} | {s.support_slip_max_mm:.3f} | "
        f"{s.support_tilt_max_deg:.3f} | {s.cop_vs_zmp_rms_mm:.1f} | {s.torque_ratio_max:.2f} | "
        f"{s.saturated_fraction * 100:.1f} %"
    )


def main(quick: bool) -> str:
    robot = sm.load_robot("hoap3")
    replay = Replay(robot)
    lines = [
        "| cost | contact | headroom Γ | CoP inset | T (s) | cost | plan (s) | own certificate | cone, no "
        "headroom | MuJoCo | yaw ° | slip mm | tilt ° | CoP−ZMP RMS mm | peak demand / limit | clipped |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    cases = [("thesis", 0.0, 0.0)] + [("cone", h, 0.005) for h in HEADROOMS] + [("cone", 0.10, 0.0)]
    if quick:
        cases = cases[:1] + cases[3:4]
    default_motion = None
    for cost in ("duration", "energy"):
        for contact, headroom, inset in cases:
            safety = Safety(tau=headroom, cop_m=inset)
            task = step_task(robot, cost=cost, contact=contact, safety=safety)
            start = time.perf_counter()
            try:
                result = exchange(Problem.build(robot, task))
            except sm.SafeMotionError as exc:
                lines.append(
                    f"| {cost} | {contact} | {headroom:.0%} | {inset * 1000:.0f} mm | — | — | — | {exc} |"
                )
                continue
            seconds = time.perf_counter() - start
            cone = certify(robot, result.motion, CONE_KINDS + TASK_KINDS).status
            sim = replay.run(result.motion)
            unit = "s" if cost == "duration" else "J"
            lines.append(
                f"| {cost} | {contact} | {headroom:.0%} | {inset * 1000:.0f} mm | "
                f"{result.motion.duration:.4f} | {result.cost:.4f} {unit} | {seconds:.1f} | "
                f"{result.certificate.status} | {cone} | "
                f"{sim_cells(sim)} |"
            )
            print(lines[-1], flush=True)
            if cost == "duration" and contact == "cone" and headroom == 0.10 and inset == 0.005:
                default_motion = result.motion
    table = "\n".join(lines)
    if default_motion is not None:
        rows = [
            "| replay of the default step | MuJoCo | yaw ° | slip mm | tilt ° | CoP−ZMP RMS mm | peak demand "
            "/ limit | clipped | wall s |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        variants = [
            ("default: 0.1 ms, kp 100, kd 2, solref 2 ms, impratio 10", PhysicsOptions(), Controller()),
            ("timestep 0.05 ms", PhysicsOptions(timestep_s=5e-5), Controller()),
            ("timestep 0.2 ms", PhysicsOptions(timestep_s=2e-4), Controller()),
            ("kp 50", PhysicsOptions(), Controller(kp=50)),
            ("kp 200", PhysicsOptions(), Controller(kp=200)),
            ("kd 1", PhysicsOptions(), Controller(kd=1)),
            ("kd 3", PhysicsOptions(), Controller(kd=3)),
            ("solref 5 ms (softer floor)", PhysicsOptions(solref=(0.005, 1.0)), Controller()),
            ("impratio 1", PhysicsOptions(impratio=1.0), Controller()),
            ("floor μ × 0.8", PhysicsOptions(mu_scale=0.8), Controller()),
            ("no feed-forward (PD only)", PhysicsOptions(), Controller(feed_forward=False)),
        ]
        for label, options, controller in variants:
            sim = Replay(robot, options).run(default_motion, controller)
            rows.append(f"| {label} | {sim_cells(sim)} | {sim.seconds:.2f} |")
            print(rows[-1], flush=True)
        table += "\n\n" + "\n".join(rows)
    return table


if __name__ == "__main__":
    print(write_result("contact", main("--quick" in sys.argv)))
