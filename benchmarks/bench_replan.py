"""Fast re-planning of the kick against full re-optimisation (SPEC §5, thesis §5.4), on the shipped atlas.

    python benchmarks/bench_replan.py [--quick]

For each ball position: the re-plan's solve time (median of 50 solves), its energy, the contact point's
error at T/2, and a full re-optimisation of the same task (exchange, same fixed T, 0.1 % margin,
certified) with its energy, time and the re-plan's energy gap. Writes benchmarks/results/replan.md.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

from safemotion.model.evaluate import electric_energy
from safemotion.plan.methods import exchange
from safemotion.plan.problem import Problem
from safemotion.replan.kick import Atlas, Replanner, default_atlas_path
from safemotion.robot.load import load_robot
from safemotion.tasks.kick import kick_task

TARGETS = [(0.012, 0.03), (0.008, 0.0305), (0.027, 0.03), (0.031, 0.0295), (0.043, 0.03), (0.01, 0.0215),
           (-0.008, 0.03)]


def main(quick: bool = False) -> str:
    robot = load_robot("hoap3")
    atlas = Atlas.load(default_atlas_path())
    replanner = Replanner(robot, atlas)
    rows = ["| ball x (cm) | h (cm) | box (x, h) | re-plan solve (ms, median of 50) | contact error (mm) "
            "| re-plan energy (J) | full re-optimisation (J) | its time (s) | gap |",
            "|---|---|---|---|---|---|---|---|---|"]
    for x, h in TARGETS[:3] if quick else TARGETS:
        try:
            replanner.solve(x, h)
        except Exception as exc:  # noqa: BLE001 — report and continue
            rows.append(f"| {x * 100:.2f} | {h * 100:.2f} | outside every box: {exc} | | | | | | |")
            continue
        times = []
        for _ in range(50):
            result = replanner.solve(x, h)
            times.append(result.seconds)
        motion = replanner.motion(result, x, h)
        energy = electric_energy(robot, motion)
        start = time.perf_counter()
        full = exchange(Problem.build(robot, kick_task(robot, x, h, atlas.support, duration=atlas.duration)))
        seconds = time.perf_counter() - start
        gap = (energy - full.cost) / full.cost * 100
        rows.append(f"| {x * 100:.2f} | {h * 100:.2f} | ({result.entry.x_m * 100:.1f}, {result.entry.h_m * 100:.1f}) "
                    f"| {statistics.median(times) * 1000:.2f} | {result.position_error_m * 1000:.1e} | {energy:.4f} "
                    f"| {full.cost:.4f} ({full.certificate.status}) | {seconds:.1f} | {gap:+.2f} % |")
        print(rows[-1], flush=True)
    text = (f"Kick re-planning on the shipped atlas ({len(atlas.entries)} boxes, T = {atlas.duration} s), "
            "this machine.\n\n" + "\n".join(rows) + "\n")
    out = Path(__file__).parent / "results" / "replan.md"
    out.parent.mkdir(exist_ok=True)
    out.write_text(text)
    return text


if __name__ == "__main__":
    print(main("--quick" in sys.argv))
