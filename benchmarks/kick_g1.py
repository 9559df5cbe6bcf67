"""The kick on the Unitree G1 (issue 27 item 5): HOAP-3's kick scaled by the G1's proportions, planned,
certified, replayed in MuJoCo, and re-planned inside its shipped atlas.

    python benchmarks/kick_g1.py

Writes benchmarks/results/kick_g1.md: the kick's scale; the certified optimum (duration, energy, IPOPT
time, the worst certified margins, peak torques); its MuJoCo replay (fall, support slip, contact point
at the impact against the target); the atlas (boxes, half-widths, coverage); re-plan solve times (median
of 50 at a few balls, then 1,000 random balls of the covered rectangle); the fallback full re-plan.
"""

from __future__ import annotations

import platform
import statistics
import time

import numpy as np
from _results import half_width_rows, write_result

from safemotion.certify.certificate import certify
from safemotion.model.evaluate import Evaluator
from safemotion.plan.methods import exchange
from safemotion.plan.problem import Problem
from safemotion.replan.fast import fast_replan
from safemotion.replan.kick import Atlas, Replanner, atlas_layout, default_atlas_path
from safemotion.robot.load import load_robot
from safemotion.simulate.replay import Replay
from safemotion.tasks.kick import kick_scale, kick_task

BALLS = [(0.0276, 0.0827), (0.031, 0.084), (0.020, 0.078), (0.036, 0.088)]  # m, inside the rectangle
OUTSIDE = (0.05, 0.0827)  # m: beyond every box (the fallback)


class SeriesReplay(Replay):
    """A `Replay` that keeps the series it measured (`series`: NumPy arrays by name)."""

    def _summary(self, rec, *args, **kwargs):
        self.series = {k: np.array(v) for k, v in rec.series.items()}
        return super()._summary(rec, *args, **kwargs)


def cpu() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            name = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        name = platform.processor() or "unknown CPU"
    import os

    return f"{name}, {os.cpu_count()} cores"


def main() -> str:
    robot = load_robot("g1")
    s = kick_scale(robot)
    lines = [
        f"# The kick on the Unitree G1 ({cpu()})",
        "",
        f"HOAP-3's kick × the G1's leg ratio {s.leg:g} (lengths) and √{s.leg:g} (speed, same Froude number): "
        f"ball {s.ball_diameter * 100:.2f} cm, x = {s.x * 100:.3f} cm ahead of the support toe, hit at "
        f"h = {s.h * 100:.3f} cm, {s.speed:.4f} m/s forward; contact model: the sole's wrench cone.",
        "",
    ]
    start = time.perf_counter()
    problem = Problem.build(robot, kick_task(robot))
    built = time.perf_counter() - start
    result = exchange(problem)
    motion, cert = result.motion, result.certificate
    sec = result.seconds
    margins = cert.margins()
    worst = [f"{cert.constraints[k]} {margins[k]:.3g} %" for k in np.argsort(margins)[:6]]
    ev = Evaluator.build(robot, motion.support)
    v = ev.at_times(motion, np.linspace(0, motion.duration, 4001))
    ratio = np.abs(v["tau"]).max(axis=0) / robot.limit_array("tau_max")
    k = int(np.argmax(ratio))
    recheck = certify(robot, motion)
    lines += [
        "## The certified optimum (`safemotion kick plan --robot g1`)",
        "",
        "| duration T | energy | certificate | IPOPT | plan (total) | model build |",
        "|---|---|---|---|---|---|",
        f"| {motion.duration:.5f} s | {result.cost:.4f} J | {cert.status}, {len(cert.constraints)} "
        f"constraints × {cert.upper.shape[1]} intervals | {sec['solver']:.2f} s, {result.iterations} "
        f"iterations, {len(result.rounds)} rounds | {sec['total']:.2f} s | {built:.1f} s |",
        "",
        f"Worst certified margins (% of range): {', '.join(worst)}. Peak torque "
        f"{ratio[k]:.2f} × the limit ({robot.leg_joints[k]}); the ankles "
        f"{max(ratio[[4, 5, 10, 11]]):.2f} × their 35 N·m at most. Re-proven on its own: {recheck.status}.",
        "",
    ]
    replay = SeriesReplay(robot)
    sim = replay.run(motion)
    t, cop, zmp = (replay.series[k] for k in ("t", "cop", "zmp"))
    err = np.linalg.norm(cop - zmp, axis=1)[(t <= motion.duration) & (t > 0)]
    err = err[np.isfinite(err)]
    lines += [
        "## MuJoCo replay (`safemotion simulate motion.json`)",
        "",
        "| fell | support slip while loaded | support yaw | support tilt | contact point at impact vs target "
        "| impact speed | peak torque demand | CoP vs planned ZMP (RMS) |",
        "|---|---|---|---|---|---|---|---|",
        f"| {sim.fell} | {sim.support_slip_loaded_max_mm:.3f} mm | {sim.support_yaw_max_deg:.3f}° | "
        f"{sim.support_tilt_max_deg:.3f}° | {sim.impact_error_mm:.3f} mm | {sim.impact_speed_m_s:.3f} m/s "
        f"(planned {s.speed:.3f}) | {sim.torque_ratio_max:.3f} × limit | {sim.cop_vs_zmp_rms_mm:.2f} mm |",
        "",
        f"The CoP's RMS is the replay's first sample's (t = 0, the soles not yet loaded): without it "
        f"{np.sqrt(np.mean(err**2)) * 1e3:.2f} mm RMS, {err.max() * 1e3:.2f} mm at most.",
        "",
    ]
    atlas = Atlas.load(default_atlas_path("g1"))
    replanner = Replanner(robot, atlas)
    widths = np.array([e.box.lower_offset + e.box.upper_offset for e in atlas.entries]) / 2
    cov = atlas.coverage.summary()
    energies = [e.energy_j for e in atlas.entries]
    (x0, x1), (h0, h1) = atlas_layout(robot).rectangle
    lines += [
        f"## The atlas (`src/safemotion/data/kick_atlas_g1.json`, T = {atlas.duration:.4f} s)",
        "",
        f"{len(atlas.entries)} boxes; coverage map {cov['covered_cells']}/{cov['cells']} cells of 0.5 mm of "
        f"x ∈ [{x0 * 100:g}, {x1 * 100:g}] cm, h ∈ [{h0 * 100:g}, {h1 * 100:g}] cm "
        f"({'no hole' if cov['complete'] else 'HOLES'}), worst bound {cov['worst_bound_m'] * 1e6:.1f} µm; "
        f"box centres' energy {min(energies):.1f}–{max(energies):.1f} J.",
        "",
        *half_width_rows(atlas.entries[0].box.names, widths),
        "",
        "## Re-planning inside the boxes (`safemotion kick replan --robot g1 --x-cm X --h-cm H`)",
        "",
        "| ball x (cm) | h (cm) | box (x, h) | solve (ms, median of 50) | contact error (mm) | energy (J) "
        "| re-proof of the motion |",
        "|---|---|---|---|---|---|---|",
    ]
    for x, h in BALLS:
        times = [replanner.solve(x, h).seconds for _ in range(50)]
        fast = fast_replan(replanner, x, h)
        r = fast.result
        lines.append(
            f"| {x * 100:.2f} | {h * 100:.2f} | ({r.entry.x_m * 100:.2f}, {r.entry.h_m * 100:.2f}) | "
            f"{statistics.median(times) * 1000:.2f} | {r.position_error_m * 1000:.1e} | "
            f"{fast.energy_j:.2f} | {fast.proof.status}, {fast.proof_s * 1000:.0f} ms |"
        )
        print(lines[-1], flush=True)
    rng = np.random.default_rng(0)
    balls = np.stack([rng.uniform(x0, x1, 1000), rng.uniform(h0, h1, 1000)], 1)
    ms = np.array([replanner.solve(float(x), float(h)).seconds for x, h in balls]) * 1000
    start = time.perf_counter()
    fallback, _ = replanner.full_plan(*OUTSIDE)
    fallback_s = time.perf_counter() - start
    lines += [
        "",
        f"1,000 random balls of the rectangle: solve median **{np.median(ms):.2f} ms**, 95th percentile "
        f"{np.percentile(ms, 95):.2f} ms, max {ms.max():.2f} ms.",
        "",
        f"Fallback (x = {OUTSIDE[0] * 100:g} cm, h = {OUTSIDE[1] * 100:g} cm, outside every box): full "
        f"certified re-plan in **{fallback_s:.1f} s** ({fallback.certificate.status}, "
        f"{fallback.cost:.2f} J).",
    ]
    return write_result("kick_g1", "\n".join(lines))


if __name__ == "__main__":
    print(main())
