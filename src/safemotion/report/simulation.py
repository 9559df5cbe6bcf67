"""Plot of a physics replay: planned against simulated (CoP/ZMP, support foot, tracking, torque demand)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from safemotion.report.plots import save_figure  # noqa: E402
from safemotion.robot.load import Robot  # noqa: E402
from safemotion.simulate.replay import LOADED_SHARE, Simulation, loaded_slip_series  # noqa: E402
from safemotion.trajectory.motion import Motion  # noqa: E402


def plot_simulation(robot: Robot, motion: Motion, sim: Simulation, path: Path) -> Path:
    s = sim.series
    t = s["t"]
    walk = len(sim.landings) > 1  # several supports: the world is the first support sole frame
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    sole = robot.soles[motion.support]
    for i, (ax, axis) in enumerate(zip(axes[0], "xy")):
        ax.plot(t, 1e3 * s["zmp"][:, i], color="tab:blue", lw=1.5, label="planned ZMP")
        ax.plot(t, 1e3 * s["cop"][:, i], color="tab:orange", lw=1, label="simulated CoP (support sole)")
        if not walk:
            for edge in sole[axis]:
                ax.axhline(1e3 * edge, color="tab:red", lw=1)
        ax.set_ylabel(f"{axis} (mm, {'world: first support sole frame' if walk else 'support sole frame'})")
        ax.axvline(motion.duration, color="gray", ls=":", lw=1)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    ax = axes[1, 0]
    weight = sim.model["mass_kg"] * 9.81  # N
    for foot, colour in (("right", "tab:red"), ("left", "tab:blue")):
        loaded = s[f"fz_{foot}"] >= LOADED_SHARE * weight
        ax.plot(
            t,
            1e3 * loaded_slip_series(s[f"xy_{foot}"], loaded),
            color=colour,
            label=f"{foot} sole slip while loaded (mm)",
        )
        ax.plot(
            t, s[f"fz_{foot}"] / weight, color=colour, lw=0.7, ls="--", label=f"{foot} sole load / weight"
        )
    if not walk:
        ax.plot(t, np.abs(s["yaw"]), label="support yaw (°)")
        ax.plot(t, s["tilt"], label="support tilt (°)")
    if not walk:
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
    fig.suptitle(
        f"MuJoCo replay of {(motion.task or {}).get('name', 'motion')}"
        f"{' and what follows' if sim.duration_s > motion.duration else ''} "
        f"(T = {sim.duration_s:.3f} s, then "
        f"{sim.hold_s:.1f} s hold): {verdict}; torques clipped at the limits: {sim.controller['clip']}"
    )
    return save_figure(fig, path)


def write_replay(replayed, out: str | Path) -> tuple[Path, Path]:
    """simulation.json (the files replayed, as their final paths, and every measured number) and
    simulation.png of a `simulate.files.FileReplay`, into `out`."""
    from safemotion.io import write_document
    from safemotion.output import final

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = replayed.files
    named = [str(final(f)) for f in files] if len(files) > 1 else str(final(files[0]))
    document = {"motion": named, **replayed.simulation.to_dict()}
    path = write_document(out / "simulation.json", "simulation", document)
    plot = plot_simulation(replayed.robot, replayed.motions[0], replayed.simulation, out / "simulation.png")
    return path, plot
