"""Plots of one library step (`safemotion library show`): the swing's ZMP against its support sole, the
transfer's ZMP and each foot's CoP against both soles, the 8 corner forces and the load ramp, and every
joint's torque and speed against its limits (fractions of the limit) over the whole step."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from safemotion.atomic import atomic_path  # noqa: E402
from safemotion.model.evaluate import motion_values  # noqa: E402
from safemotion.robot.load import Robot  # noqa: E402
from safemotion.tasks.postures import sole_polygon  # noqa: E402

SAMPLES = 400


def _evaluate(robot: Robot, motion) -> tuple[np.ndarray, dict]:
    t = np.linspace(0.0, motion.duration, SAMPLES)
    return t, motion_values(robot, motion, t)


def _outline(ax, poly, **kw):
    ax.plot(*np.vstack([poly, poly[:1]]).T, **kw)


def _landed_yaw(transfer) -> tuple[np.ndarray, float]:
    target = np.asarray(transfer.task["chain_target"])
    return target, float(np.arctan2(target[6], target[3]))  # row-major rotation: R[1,0], R[0,0]


def _panel_pressure(ax, robot: Robot, transfer, d: dict, swing_zmp: np.ndarray | None = None, name: str = ""):
    """ZMP and each foot's centre of pressure against both soles (support sole frame)."""
    support, arriving = transfer.support, "left" if transfer.support == "right" else "right"
    target, yaw = _landed_yaw(transfer)
    _outline(ax, sole_polygon(robot, support), color="k", label=f"{support} sole (support)")
    _outline(
        ax,
        sole_polygon(robot, arriving, target[0], target[1], yaw),
        color="0.5",
        ls="--",
        label=f"{arriving} sole (landed)",
    )
    if swing_zmp is not None:
        ax.plot(*swing_zmp.T, label="ZMP, swing", color="C0")
    ax.plot(*d["zmp"].T, label="ZMP, transfer", color="C1")
    ax.plot(*d["cop_departing"].T, label="CoP departing foot", color="C2", lw=0.8)
    ax.plot(*d["cop_arriving"].T, label="CoP arriving foot", color="C3", lw=0.8)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, support sole frame)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{'step ' + name + ': ' if name else ''}ZMP and centres of pressure")
    ax.legend(fontsize=7)


def _panel_corners(ax, tt: np.ndarray, d: dict):
    """The 8 normal corner forces of the transfer and its load ramp K."""
    corners = ("toe_left", "toe_right", "heel_left", "heel_right")
    for i, c in enumerate(corners):
        ax.plot(tt, d["corners_departing"][:, i], color=f"C{i}", label=f"departing {c}")
        ax.plot(tt, d["corners_arriving"][:, i], color=f"C{i}", ls="--", label=f"arriving {c}")
    ax.axhline(0, color="k", lw=0.5)
    ax2 = ax.twinx()
    ax2.plot(tt, d["load"][:, 0], color="k", lw=1.5, label="load K on the arriving foot")
    ax2.set_ylabel("K")
    ax.set_xlabel("t (s, transfer)")
    ax.set_ylabel("normal corner force (N, ≥ 0 required)")
    ax.set_title("transfer: corner forces and load ramp")
    ax.legend(fontsize=6, ncol=2)


def plot_double_support(robot: Robot, transfer, path: str | Path) -> Path:
    """A double-support motion alone: ZMP and CoPs against both soles, corner forces and load ramp."""
    from safemotion.report.plots import save_figure

    tt, d = _evaluate(robot, transfer)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    _panel_pressure(axes[0], robot, transfer, d)
    _panel_corners(axes[1], tt, d)
    return save_figure(fig, Path(path))


def plot_step(robot: Robot, library, name: str, out: str | Path) -> list[Path]:
    """Write `out`/step_NAME.png (and return its path)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    swing, transfer = library.motion(name, "swing"), library.motion(name, "transfer")
    (ts, s), (tt, d) = _evaluate(robot, swing), _evaluate(robot, transfer)
    fig, axes = plt.subplots(2, 2, figsize=(12, 9))
    _panel_pressure(axes[0, 0], robot, transfer, d, s["zmp"], name)
    _panel_corners(axes[0, 1], tt, d)
    t_all = np.concatenate([ts, swing.duration + tt])
    for row, (key, lim) in enumerate((("tau", "tau_max"), ("dq", "dq_max"))):
        ax = axes[1, row]
        limits = robot.limit_array(lim)
        values = np.vstack([s[key], d[key]]) / limits
        for j, joint in enumerate(robot.leg_joints):
            ax.plot(t_all, values[:, j], lw=0.8, label=joint)
        ax.axhline(1, color="r", lw=1)
        ax.axhline(-1, color="r", lw=1)
        if key == "tau":
            headroom = 1 - float(swing.task.get("safety", {}).get("tau", 0.0))
            ax.axhline(headroom, color="r", ls=":", lw=1)
            ax.axhline(-headroom, color="r", ls=":", lw=1)
        ax.axvline(swing.duration, color="k", ls="--", lw=0.8)
        ax.set_xlabel("t (s): swing | transfer")
        ax.set_ylabel(f"{key} / limit")
        ax.set_title("joint torques (dotted: headroom)" if key == "tau" else "joint speeds")
        if row == 0:
            ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    path = out / f"step_{name}.png"
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return [path]
