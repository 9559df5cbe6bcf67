"""Plots of a planned motion: the ZMP against the sole with the grid instants and the certified
interval bounds (thesis Figs 4.11–4.12), torques and joint speeds against their limits, the swing foot.

Certified ZMP bounds: for every cover interval, rigorous enclosures of p_x and p_y (interval analysis
of p = (−M_y, M_x)/F_z over the interval) — drawn as boxes, so a reader sees the guarantee, not samples.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from safemotion.atomic import atomic_path
from safemotion.certify.certificate import Certificate, Certifier  # noqa: E402
from safemotion.certify.constraints import ConstraintInfo  # noqa: E402
from safemotion.model.evaluate import Evaluator  # noqa: E402
from safemotion.robot.load import Robot  # noqa: E402
from safemotion.trajectory.motion import Motion  # noqa: E402


def zmp_rows(model, values):
    """p_x, −p_x, p_y, −p_y (m): their suprema bound the ZMP from both sides."""
    import casadi as ca

    z = values["zmp"]
    infos = [ConstraintInfo(n, "zmp", 0.01) for n in ("px", "-px", "py", "-py")]
    return ca.vertcat(z[0], -z[0], z[1], -z[1]), infos


def zmp_bounds(robot: Robot, motion: Motion, intervals: int, certifier: Certifier | None = None):
    """(cover (K+1,) s, lower (2, K), upper (2, K)) rigorous ZMP enclosures (m, support sole frame)."""
    certifier = certifier or Certifier.build(
        robot,
        motion.support,
        motion.trajectory.coefficients.shape[1],
        rows=zmp_rows,
        ends=motion.trajectory.ends,
    )
    cert = certifier.certify(motion, intervals=intervals, tightness=0.02, decide=False)
    return cert.cover, -cert.upper[[1, 3]], cert.upper[[0, 2]]


def _sole_limits(robot: Robot, support: str):
    return robot.soles[support]["x"], robot.soles[support]["y"]


def plot_zmp(
    robot: Robot,
    motion: Motion,
    path: Path,
    instants: np.ndarray | None = None,
    intervals: int = 30,
    evaluator: Evaluator | None = None,
) -> Path:
    """ZMP in the sagittal (x) and frontal (y) planes over time, against the support sole's edges."""
    evaluator = evaluator or Evaluator.build(robot, motion.support)
    t = np.linspace(0, motion.duration, 2000)
    zmp = evaluator.at_times(motion, t)["zmp"]
    cover, lo, hi = zmp_bounds(robot, motion, intervals)
    limits = _sole_limits(robot, motion.support)
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i, (ax, label) in enumerate(zip(axes, ("sagittal: ZMP x (mm)", "frontal: ZMP y (mm)"))):
        for k in range(cover.size - 1):
            ax.fill_between(
                [cover[k], cover[k + 1]],
                1e3 * lo[i, k],
                1e3 * hi[i, k],
                color="tab:green",
                alpha=0.25,
                lw=0,
                label="certified bounds (interval analysis)" if k == 0 else None,
            )
        ax.plot(t, 1e3 * zmp[:, i], color="tab:blue", lw=1.2, label="ZMP (2000 samples)")
        if instants is not None:
            tk = np.asarray(instants) * motion.duration
            zk = evaluator.at_times(motion, tk)["zmp"][:, i]
            ax.plot(tk, 1e3 * zk, "o", ms=3, color="black", label="planner's instants")
        for edge in limits[i]:
            ax.axhline(1e3 * edge, color="tab:red", lw=1)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(
        f"ZMP against the {motion.support} sole (red): {motion.task.get('name', 'motion')}, "
        f"T = {motion.duration:.4f} s"
    )
    return save_figure(fig, path)


def plot_limits(
    robot: Robot, motion: Motion, certificate: Certificate, path: Path, evaluator: Evaluator | None = None
) -> Path:
    """Joint torques and speeds as fractions of their limits (±1), with each constraint's certified
    worst bound per interval."""
    evaluator = evaluator or Evaluator.build(robot, motion.support)
    t = np.linspace(0, motion.duration, 2000)
    out = evaluator.at_times(motion, t)
    fig, axes = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    for ax, key, limit, kind in ((axes[0], "tau", "tau_max", "tau"), (axes[1], "dq", "dq_max", "dq")):
        lim = robot.limit_array(limit)
        for j, name in enumerate(robot.leg_joints):
            ax.plot(t, out[key][:, j] / lim[j], lw=1, label=name)
        _certified_envelope(ax, certificate, kind, robot)
        ax.axhline(1, color="tab:red", lw=1)
        ax.axhline(-1, color="tab:red", lw=1)
        kept = 1 - float((certificate.stats.get("safety") or {}).get(kind, 0.0))
        if kept < 1:
            for sign in (1, -1):
                ax.axhline(sign * kept, color="tab:red", lw=1, ls="--")
        ax.set_ylabel({"tau": "torque / limit", "dq": "joint speed / limit"}[kind])
        ax.grid(alpha=0.3)
    axes[0].legend(ncol=4, fontsize=7, loc="lower left")
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(
        f"Torques and joint speeds against their limits (dashed: with the headroom kept); black: "
        f"certified worst bound per interval ({certificate.status})",
        fontsize=10,
    )
    return save_figure(fig, path)


def _certified_envelope(ax, cert: Certificate, kind: str, robot: Robot):
    """Upper envelope over joints of the certified bounds of g_max and g_min, as fractions of the limit."""
    cover = cert.cover
    up, down = np.full(cover.size - 1, -np.inf), np.full(cover.size - 1, np.inf)
    key = "tau_max" if kind == "tau" else "dq_max"
    kept = 1 - float((cert.stats.get("safety") or {}).get(kind, 0.0))  # rows are v − kept·lim ≤ 0
    for i, name in enumerate(cert.constraints):
        if cert.kinds[i] != kind:
            continue
        joint = name[name.index("[") + 1 : -1]
        lim = robot.limits[joint][key]
        if name.startswith(f"{kind}_max"):
            up = np.maximum(up, kept + cert.upper[i] / lim)  # g = v − kept·lim ≤ u ⇒ v/lim ≤ kept + u/lim
        else:
            down = np.minimum(down, -kept - cert.upper[i] / lim)
    for k in range(cover.size - 1):
        ax.plot(cover[k : k + 2], [up[k]] * 2, color="black", lw=1.5)
        ax.plot(cover[k : k + 2], [down[k]] * 2, color="black", lw=1.5)


def plot_swing_foot(robot: Robot, motion: Motion, path: Path, evaluator: Evaluator | None = None) -> Path:
    """Swing sole origin in the sagittal plane (x, z) and its lowest corner height over time."""
    from safemotion.certify.constraints import sole_corners

    evaluator = evaluator or Evaluator.build(robot, motion.support)
    t = np.linspace(0, motion.duration, 1000)
    out = evaluator.at_times(motion, t)
    p, r = out["swing_position"], out["swing_rotation"]
    swing = "left" if motion.support == "right" else "right"
    corners = np.stack(
        [p[:, 2] + r[:, 6] * cx + r[:, 7] * cy for cx, cy in sole_corners(robot, swing).values()]
    )
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.5))
    axes[0].plot(1e3 * p[:, 0], 1e3 * p[:, 2])
    axes[0].set_xlabel("x (mm)")
    axes[0].set_ylabel("z (mm)")
    axes[0].set_title("swing sole origin, sagittal plane")
    axes[0].set_aspect("equal", adjustable="datalim")
    axes[1].plot(t, 1e3 * corners.min(axis=0))
    axes[1].axhline(0, color="tab:red", lw=1)
    axes[1].set_xlabel("time (s)")
    axes[1].set_ylabel("lowest sole corner (mm)")
    for ax in axes:
        ax.grid(alpha=0.3)
    return save_figure(fig, path)


def save_figure(fig, path: Path) -> Path:
    path = Path(path)
    fig.tight_layout()
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=110)
    finally:
        plt.close(fig)
    return path
