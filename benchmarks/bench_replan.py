"""Fast re-planning of the kick against full re-optimisation (docs/SPEC.md §5.4, thesis §5.4), on the
shipped atlas.

    python benchmarks/bench_replan.py [--quick]

For each ball position: the re-plan's solve time (median of 50 solves), its energy, the contact point's
error at T/2, and a full re-optimisation of the same task (exchange, same fixed T, 0.1 % margin,
certified) with its energy, time and the re-plan's energy gap. Then 1,000 random balls of the covered
rectangle (solve time: median, 95th percentile, max), the atlas's box widths and coverage, and the
fallback (a ball outside every box: full certified re-plan) time. Writes benchmarks/results/replan.md.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np
from _results import half_width_rows

from safemotion.model.evaluate import electric_energy
from safemotion.plan.methods import exchange
from safemotion.plan.problem import Problem
from safemotion.replan.kick import COVERAGE_RECTANGLE, Atlas, Replanner, default_atlas_path
from safemotion.robot.load import load_robot
from safemotion.tasks.kick import kick_task

TARGETS = [
    (0.012, 0.03),
    (0.008, 0.0305),
    (0.027, 0.03),
    (0.031, 0.0295),
    (0.043, 0.03),
    (0.01, 0.0215),
    (-0.008, 0.03),
]


def main(quick: bool = False) -> str:
    robot = load_robot("hoap3")
    atlas = Atlas.load(default_atlas_path())
    replanner = Replanner(robot, atlas)
    rows = [
        "| ball x (cm) | h (cm) | box (x, h) | re-plan solve (ms, median of 50) | contact error (mm) "
        "| re-plan energy (J) | full re-optimisation (J) | its time (s) | gap |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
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
        rows.append(
            f"| {x * 100:.2f} | {h * 100:.2f} | ({result.entry.x_m * 100:.1f}, {result.entry.h_m * 100:.1f}) "
            f"| {statistics.median(times) * 1000:.2f} | {result.position_error_m * 1000:.1e} | {energy:.4f} "
            f"| {full.cost:.4f} ({full.certificate.status}) | {seconds:.1f} | {gap:+.2f} % |"
        )
        print(rows[-1], flush=True)
    (x0, x1), (h0, h1) = COVERAGE_RECTANGLE
    rng = np.random.default_rng(0)
    balls = np.stack([rng.uniform(x0, x1, 1000), rng.uniform(h0, h1, 1000)], 1)
    seconds = np.array([replanner.solve(float(x), float(h)).seconds for x, h in balls]) * 1000
    widths = np.array([e.box.lower_offset + e.box.upper_offset for e in atlas.entries]) / 2
    cov = atlas.coverage.summary() if atlas.coverage is not None else None
    start = time.perf_counter()
    fallback, _ = replanner.full_plan(0.07, 0.03)
    fallback_s = time.perf_counter() - start
    extra = [
        "",
        f"1,000 random balls in x ∈ [{x0 * 100:g}, {x1 * 100:g}] cm, h ∈ [{h0 * 100:g}, {h1 * 100:g}] cm: "
        f"solve median **{np.median(seconds):.2f} ms**, 95th percentile {np.percentile(seconds, 95):.2f} ms, "
        f"max {seconds.max():.2f} ms.",
        "",
        *half_width_rows(atlas.entries[0].box.names, widths),
        "",
        (
            f"Coverage map: {cov['covered_cells']}/{cov['cells']} cells of 0.5 mm proven "
            f"({'no hole' if cov['complete'] else 'holes left'}), worst bound "
            f"{cov['worst_bound_m'] * 1e6:.1f} µm, {cov['boxes_used']} boxes used."
            if cov
            else "No coverage map in this atlas."
        ),
        "",
        f"Fallback (x = 7 cm, h = 3 cm, outside every box): full certified re-plan in **{fallback_s:.1f} s** "
        f"({fallback.certificate.status}, {fallback.cost:.4f} J).",
    ]
    text = (
        f"Kick re-planning on the shipped atlas ({len(atlas.entries)} boxes, T = {atlas.duration} s), "
        "this machine.\n\n" + "\n".join(rows + extra) + "\n"
    )
    out = Path(__file__).parent / "results" / "replan.md"
    out.parent.mkdir(exist_ok=True)
    out.write_text(text)
    return text


if __name__ == "__main__":
    print(main("--quick" in sys.argv))
