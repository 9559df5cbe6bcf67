"""Plot of a physics replay: planned against simulated (CoP/ZMP, support foot, tracking, torque demand)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from safemotion.report.plots import _save  # noqa: E402
from safemotion.robot.load import Robot  # noqa: E402
from safemotion.simulate.replay import Simulation  # noqa: E402
from safemotion.trajectory.motion import Motion  # noqa: E402


def plot_simulation(robot: Robot, motion: Motion, sim: Simulation, path: Path) -> Path:
    s = sim.series
    t = s["t"]
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    sole = robot.soles[motion.support]
    for i, (ax, axis) in enumerate(zip(axes[0], "xy")):
        ax.plot(t, 1e3 * s["zmp"][:, i], color="tab:blue", lw=1.5, label="planned ZMP")
        ax.plot(t, 1e3 * s["cop"][:, i], color="tab:orange", lw=1, label="simulated CoP (support sole)")
        for edge in sole[axis]:
            ax.axhline(1e3 * edge, color="tab:red", lw=1)
        ax.set_ylabel(f"{axis} (mm, support sole frame)")
        ax.axvline(motion.duration, color="gray", ls=":", lw=1)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    ax = axes[1, 0]
    ax.plot(t, 1e3 * s["slip"], label="support slip (mm)")
    if np.any(np.isfinite(s["placed_slip"])):
        ax.plot(t, 1e3 * s["placed_slip"], label="landed sole slip (mm)")
    weight = sim.model["mass_kg"] * 9.81  # N
    ax.plot(t, s["support_fz"] / weight, color="k", lw=0.8, ls="--", label="support sole load / weight")
    ax.plot(t, np.abs(s["yaw"]), label="support yaw (°)")
    ax.plot(t, s["tilt"], label="support tilt (°)")
    ax.plot(t, 1e3 * s["base_drop"], label="base drop (mm)")
    ax.set_xlabel("time (s)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax = axes[1, 1]
    ax.plot(t, np.degrees(np.abs(s["q_err"]).max(axis=1)), label="worst joint tracking error (°)")
    ax.plot(t, s["ratio"], label="torque demand / limit (worst joint)")
    ax.axhline(1, color="tab:red", lw=1)
    ax.set_xlabel("time (s)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    verdict = "FELL" if sim.fell else "stayed up"
    fig.suptitle(f"MuJoCo replay of {(motion.task or {}).get('name', 'motion')}{' and what follows' if sim.duration_s > motion.duration else ''} (T = {sim.duration_s:.3f} s, then "
                 f"{sim.hold_s:.1f} s hold): {verdict}; torques clipped at the limits: {sim.controller['clip']}")
    return _save(fig, path)
