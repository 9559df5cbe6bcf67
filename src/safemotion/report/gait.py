"""The continuous gait walked and shown (`safemotion gait`): a gait folder (`library.gait`) chained into a
walk — start, `cycles` × (swing, transfer, mirrored swing, mirrored transfer), stop; every join checked
exactly —, its speed and electric energy per metre against a stop-and-go walk of the step library over the
same distance, written as a walk document any verifier reads (`safemotion.plan/1`, `interop.ours`) and as
report.html: the robot walking in 3D, optionally beside its MuJoCo replay. World: the first support sole's
frame (x forward, y left, m)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from safemotion.interop.ours import from_chain
from safemotion.io import json_text, write_document, write_text
from safemotion.library.gait import gait_walk, load_gait
from safemotion.model.evaluate import electric_energy
from safemotion.output import final
from safemotion.report.html_report import LEGEND, animate_walk, draw_pieces, simulation_section
from safemotion.report.page import facts, write_page
from safemotion.report.viewer3d import Placed, Scene3D
from safemotion.robot.load import Robot
from safemotion.trajectory.chain import check_chain
from safemotion.trajectory.motion import Motion


def _xy_yaw(pose: dict) -> np.ndarray:
    return np.array([pose["x"], pose["y"], pose["yaw"]], float)


def _midpoint(phase: dict) -> np.ndarray:
    """(x, y) m between the two soles of a double-support phase (world)."""
    soles = [_xy_yaw(p)[:2] for p in phase["contacts"].values()]
    return np.mean(soles, axis=0)


def gait_chain(robot: Robot, folder: str | Path, cycles: int) -> tuple[list[Motion], dict]:
    """The walk's motions, their joins checked exactly, and its `safemotion.plan/1` document."""
    named = gait_walk(robot, load_gait(robot, folder), cycles, named=True)
    check_chain(named)
    motions = [m for _, m in named]
    return motions, from_chain([m.to_dict() for m in motions])


def gait_figures(robot: Robot, motions: list[Motion], plan: dict) -> dict:
    """Duration (s), distance (m: the midpoint between the soles, standing at the start to standing at the
    end), electric energy (J, the thesis's motor model, each motion by its own model), speed, J/m."""
    distance = float(np.linalg.norm(_midpoint(plan["phases"][-1]) - _midpoint(plan["phases"][0])))
    steps = sum((m.task or {}).get("phase", "single") == "single" for m in motions)
    return _figures(robot, motions, distance, steps)


def _figures(robot: Robot, motions: list[Motion], distance: float, steps: int) -> dict:
    """`steps`, duration (s), `distance` (m), electric energy (J), speed (m/s), energy per metre (J/m)."""
    duration = float(sum(m.duration for m in motions))
    energy = float(sum(electric_energy(robot, m) for m in motions))
    return {
        "steps": steps,
        "duration_s": duration,
        "distance_m": distance,
        "energy_j": energy,
        "speed_m_s": distance / duration,
        "energy_j_per_m": energy / distance if distance > 0 else math.inf,
    }


def stop_and_go_figures(robot: Robot, distance_m: float) -> dict:
    """The same figures for the stop-and-go walk of `robot`'s shipped step library (optimal A*, no
    obstacle) to a goal `distance_m` straight ahead (tolerance 1 cm), from feet side by side."""
    from safemotion.library.store import Library
    from safemotion.navigate.follow import robot_frame
    from safemotion.navigate.footsteps import StepSet, astar
    from safemotion.navigate.scene import scene_from_dict
    from safemotion.robot.registry import bundled

    steps = StepSet(robot, Library.load(bundled(robot.name).step_library, robot))
    scene = scene_from_dict(
        {
            "format": "safemotion.scene/1",
            "robot": robot.name,
            "start": {"support": "right", "x": 0.0, "y": 0.0, "yaw_deg": 0.0},
            "goal": {"x": distance_m, "y": 0.0, "tolerance_m": 0.01},
            "obstacles": [],
        }
    )
    plan = astar(steps, scene)
    start = robot_frame(steps, plan.poses[0], "L4")[:2]
    end = robot_frame(steps, plan.poses[-1], plan.moves[-1].end)[:2]
    motions = [steps.library.motion(m.name, part) for m in plan.moves for part in ("swing", "transfer")]
    return _figures(robot, motions, float(np.linalg.norm(end - start)), len(plan.moves))


def gait_scene(robot: Robot, motions: list[Motion], plan: dict) -> Scene3D:
    """The walk in 3D: each motion placed at its support sole's pose in the walk document."""
    scene = Scene3D(robot)
    pieces = [
        Placed(m, _xy_yaw(phase["contacts"][m.support]), phase["t0"])
        for m, phase in zip(motions, plan["phases"])
    ]
    marker = draw_pieces(scene, robot, pieces, polygons=False)
    animate_walk(scene, pieces, marker)
    return scene


def _row(label: str, f: dict) -> tuple[str, str]:
    return (
        label,
        f"{f['steps']} steps, {f['distance_m']:.3f} m in {f['duration_s']:.2f} s: {f['speed_m_s']:.3f} m/s; "
        f"{f['energy_j']:.2f} J, {f['energy_j_per_m']:.1f} J/m",
    )


def write_gait_report(
    robot: Robot, folder: str | Path, cycles: int, out: str | Path, simulate: bool = False, html: bool = True
) -> list[str]:
    """walk_plan.json (`safemotion.plan/1`), gait.json (the figures) and, with `html`, report.html of the
    gait of `folder` walked `cycles` times, into `out`; `simulate`: replayed in MuJoCo as one run first
    (simulation.json, simulation.png, shown in the report). Returns the lines the command prints."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    motions, plan = gait_chain(robot, folder, cycles)
    gait = gait_figures(robot, motions, plan)
    stop_go = stop_and_go_figures(robot, gait["distance_m"])
    write_document(out / "walk_plan.json", "plan", plan)
    write_text(out / "gait.json", json_text({"robot": robot.name, "gait": gait, "stop_and_go": stop_go}))
    lines = [
        f"chain       {len(motions)} motions, every join exact (q, q̇, q̈ equal as rationals)",
        "gait        " + _row("", gait)[1],
        "stop-and-go " + _row("", stop_go)[1] + " (the step library, optimal A*, the same distance)",
    ]
    if simulate:
        lines += _replay(robot, motions, out)
    if html:
        scene = gait_scene(robot, motions, plan)
        rows = [
            ("3D view", f"{scene.duration:.2f} s of walking shown at real time; {LEGEND}"),
            _row("continuous gait", gait),
            _row("stop-and-go, same distance", stop_go),
            ("verify it", f"safemotion verify {out / 'walk_plan.json'}: every phase, join and contact"),
        ]
        sections = [("Summary", "<pre>" + "\n".join(lines) + "</pre>" + facts(rows))]
        sim = simulation_section([out])
        if sim:
            sections.append(sim)
        title = f"continuous gait, {gait['steps']} steps — {robot.name}"
        report = write_page(out / "report.html", title, scene.page(title, 1.0), sections)
        lines.append(f"report      {final(report)}")
    return lines


def _replay(robot: Robot, motions: list[Motion], out: Path) -> list[str]:
    """The walk replayed in MuJoCo as one run: simulation.json, simulation.png; the lines to print."""
    from safemotion.report.simulation import plot_simulation
    from safemotion.simulate.replay import Replay

    sim = Replay(robot).run(motions)
    write_document(out / "simulation.json", "simulation", {"motion": "walk_plan.json", **sim.to_dict()})
    plot_simulation(robot, motions[0], sim, out / "simulation.png")
    landing = max((x["error_mm"] for x in sim.landings), default=float("nan"))
    return [
        f"physics     {'FELL' if sim.fell else 'stayed up'}; landings ≤ {landing:.2f} mm from their planned "
        f"world poses, loaded slip ≤ {sim.loaded_slip_max_mm:.2f} mm, demand ≤ {sim.torque_ratio_max:.3f} × "
        "limit"
    ]
