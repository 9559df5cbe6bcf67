"""Replay motion files in physics: one motion, several back to back (a step's swing then its transfer) or a
whole walk (`safemotion.walk/1`), on the robot the files name, with what their certificates are worth and
the measured outcome as the lines `safemotion simulate` prints."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from safemotion.certify.binding import Standing, status
from safemotion.certify.verify import file_robot
from safemotion.errors import SafeMotionError
from safemotion.io import FORMATS, read_document
from safemotion.navigate.footsteps import compose
from safemotion.navigate.walk import walk_motions, walk_placements, walk_standing
from safemotion.robot.load import Robot
from safemotion.simulate.mjcf import PhysicsOptions
from safemotion.simulate.replay import LOADED_SHARE, Controller, Replay, Simulation
from safemotion.trajectory.motion import read_motion


@dataclass
class FileReplay:
    """Replayed files: their motions in order, the walk they came from (or None), the robot, the standing
    of every motion's certificate (recomputed, never taken from the file) and the physics outcome."""

    files: list[str]
    motions: list
    walk: dict | None
    robot: Robot
    standings: list[Standing]
    controller: Controller
    simulation: Simulation

    def standing_line(self) -> str:
        bad = [st.reason for st in self.standings if not st.certified]
        if not bad:
            return f"every replayed motion CERTIFIED ({len(self.standings)}; bound to its content by SHA-256)"
        return (
            f"{len(bad)} of {len(self.standings)} replayed motions NOT certified ({bad[0]}): the replay is "
            "physics only"
        )

    def final_foot(self) -> tuple[str, np.ndarray, float, float | None]:
        """A walk's last swing sole where physics left it: (foot, its world (x, y, yaw), its distance (m) to
        where the plan lands it, its distance (m) to the scene's goal or None)."""
        sim, fs = self.simulation, self.walk["footsteps"]
        origin = np.asarray(self.walk["steps"][0]["support_pose"], float)
        last = fs["steps"][-1]
        foot = "left" if last["support"] == "right" else "right"
        end = compose(origin, np.r_[sim.series[f"xy_{foot}"][-1], sim.series[f"yaw_{foot}"][-1]])
        miss = float(np.hypot(*(end[:2] - np.asarray(last["landing_pose"][:2]))))
        goal = fs.get("goal")
        return foot, end, miss, None if goal is None else float(np.hypot(*(end[:2] - goal)))

    def lines(self) -> list[str]:
        """What the replay measured, as printed by `safemotion simulate`."""
        sim = self.simulation
        lines = [
            f"physics replay  {'FELL' if sim.fell else 'stayed up'} ({sim.duration_s:.3f} s motion + "
            f"{sim.hold_s:.1f} s hold, MuJoCo, {sim.model['timestep_s'] * 1000:.2f} ms steps, PD kp "
            f"{sim.controller['kp']:.4g} kd {sim.controller['kd']:.4g}, torques "
            f"{'clipped at' if self.controller.clip else 'not clipped to'} the limits; {sim.seconds:.2f} s "
            "wall)"
        ]
        if len({m.support for m in self.motions}) == 1:
            lines.append(
                f"support foot    tilt {sim.support_tilt_max_deg:.3f}°, slip "
                f"{sim.support_slip_loaded_max_mm:.3f} mm while loaded (≥ {LOADED_SHARE:.0%} of the weight; "
                f"{sim.support_slip_max_mm:.3f} mm at any load), yaw {sim.support_yaw_max_deg:.3f}°"
            )
        if len(sim.landings) > 1:
            worst = max(sim.landings, key=lambda x: x["error_mm"])
            lines.append(
                f"steps           {len(sim.landings)} landings, worst {worst['error_mm']:.2f} mm and "
                f"{max(x['yaw_error_deg'] for x in sim.landings):.3f}° from the plan; soles slipped ≤ "
                f"{sim.loaded_slip_max_mm:.3f} mm and turned ≤ {sim.loaded_yaw_max_deg:.3f}° while loaded"
            )
        if self.walk is not None:
            foot, end, miss, to_goal = self.final_foot()
            line = (
                f"final foot      {foot} sole at ({end[0]:.4f}, {end[1]:.4f}) m, {miss * 1e3:.2f} mm from "
                "its plan"
            )
            if to_goal is not None:
                line += (
                    f", {to_goal:.4f} m from the goal "
                    f"(tolerance {self.walk['footsteps'].get('tolerance_m')} m)"
                )
            lines.append(line)
        elif len(self.motions) > 1:
            lines.append(
                f"landed foot     {sim.landing_error_mm:.3f} mm and {sim.landing_yaw_error_deg:.3f}° from "
                f"the plan; then slip {sim.placed_slip_loaded_max_mm:.3f} mm while loaded "
                f"({sim.placed_slip_max_mm:.3f} mm at any load), yaw {sim.placed_yaw_max_deg:.3f}°"
            )
        lines.append(
            f"tracking        max {sim.tracking_error_max_deg:.3f}°, CoP vs planned ZMP "
            f"{sim.cop_vs_zmp_rms_mm:.2f} mm RMS, peak torque demand {sim.torque_ratio_max:.3f} × limit"
        )
        if sim.impact_error_mm is not None:
            lines.append(
                f"impact          contact point {sim.impact_error_mm:.2f} mm from the target, "
                f"forward speed {sim.impact_speed_m_s:.3f} m/s"
            )
        lines.append(f"certificate     {self.standing_line()}")
        return lines


def read_replayed(files: list[str | Path]) -> tuple[list, dict | None]:
    """The motions of `files` in order (a walk file alone holds a whole sequence) and the walk, if one."""
    motions, walk = [], None
    for f in files:
        data = read_document(f, ("motion", "walk"))
        if data.get("format") == FORMATS["walk"]:
            if len(files) > 1:
                raise SafeMotionError("a walk file is replayed on its own, not with other motion files")
            walk = data
            motions += walk_motions(data)[0]
        else:
            motions.append(read_motion(f))
    return motions, walk


def replay_files(
    files: list[str | Path],
    controller: Controller = Controller(),
    options: PhysicsOptions = PhysicsOptions(),
    hold_s: float = 1.0,
    robot_file: str | None = None,
) -> FileReplay:
    """Replay `files` back to back in MuJoCo (the final posture held `hold_s` s) on the robot the first one
    names (or the description `robot_file`)."""
    files = [str(f) for f in files]
    motions, walk = read_replayed(files)
    first = read_document(files[0], ("motion", "walk"))
    fixed = getattr(motions[0], "fixed_joints", None) or first.get("fixed_joints") or None
    robot = file_robot(motions[0].robot, files[0], fixed, robot_file)
    if walk is not None:
        standings = [st for _, _, st in walk_standing(robot, walk)]
    else:
        standings = [status(robot, read_document(f, "motion"), m) for f, m in zip(files, motions)]
    replay = Replay(robot, options)
    controller = controller.for_robot(robot, replay.workspace)  # the gains it leaves None: the robot's
    placements = walk_placements(walk) if walk is not None else None  # where each step was planned
    sim = replay.run(
        motions if len(motions) > 1 else motions[0], controller, hold_s=hold_s, placements=placements
    )
    return FileReplay(files, motions, walk, robot, standings, controller, sim)
