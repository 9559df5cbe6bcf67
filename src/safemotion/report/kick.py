"""Kick re-planning reports: reachable ball positions (thesis Fig. 5.7), box tables (Tables 5.3/5.4),
foot trajectory and ZMP of re-planned motions with the envelope of the box's motions (Fig. 5.8)."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from safemotion.model.evaluate import Evaluator  # noqa: E402
from safemotion.replan.kick import POSITION_TOLERANCE, Replanner  # noqa: E402
from safemotion.trajectory.motion import Motion  # noqa: E402


def reachable_set(replanner: Replanner, xs: np.ndarray, hs: np.ndarray, reach: float = 0.006) -> np.ndarray:
    """(len(hs), len(xs)) bool: some box (centre within `reach` m) holds a motion meeting (x, h)."""
    velocity = np.array([replanner.atlas.speed, 0.0, 0.0])
    out = np.zeros((hs.size, xs.size), bool)
    for i, h in enumerate(hs):
        for j, x in enumerate(xs):
            _, target = replanner.target(x, h)
            for entry in replanner.atlas.entries:
                if abs(entry.x_m - x) > reach or abs(entry.h_m - h) > reach:
                    continue
                if replanner.solve_in(entry, target, velocity)[1] <= POSITION_TOLERANCE:
                    out[i, j] = True
                    break
    return out


def ranges(xs: np.ndarray, mask: np.ndarray) -> list[tuple[float, float]]:
    """Contiguous runs of True in `mask` as (first, last) values of xs."""
    runs, start = [], None
    for k, m in enumerate(mask):
        if m and start is None:
            start = k
        if (not m or k == mask.size - 1) and start is not None:
            end = k if m else k - 1
            runs.append((float(xs[start]), float(xs[end])))
            start = None
    return runs


def plot_reachable(replanner: Replanner, xs: np.ndarray, hs: np.ndarray, mask: np.ndarray, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(8, 4.2), constrained_layout=True)
    step_x, step_h = (xs[1] - xs[0]) * 100, (hs[1] - hs[0]) * 100
    ax.imshow(mask, origin="lower", aspect="auto", cmap="Greens", vmin=0, vmax=1.4,
              extent=(xs[0] * 100 - step_x / 2, xs[-1] * 100 + step_x / 2, hs[0] * 100 - step_h / 2,
                      hs[-1] * 100 + step_h / 2))
    cx = [e.x_m * 100 for e in replanner.atlas.entries]
    ch = [e.h_m * 100 for e in replanner.atlas.entries]
    ax.plot(cx, ch, "k+", ms=8, label="box centres (certified optima planned with room)")
    ax.set_xlabel("ball distance x ahead of the support toe (cm)")
    ax.set_ylabel("impact height h (cm)")
    ax.set_title(f"Ball positions reachable by re-planning inside the proven boxes ({len(cx)} boxes)")
    ax.legend(loc="upper right", fontsize=8)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_replan(robot, replanner: Replanner, motion: Motion, centre: Motion, samples: list[Motion], path: Path) -> Path:
    """Swing-foot contact point (x, z) and ZMP (x, y) over time: the re-planned motion, the box centre,
    and the envelope of motions sampled from the box (corners and random points; the certificate, not
    this envelope, is the proof)."""
    ev = Evaluator.build(robot, motion.support)
    t = np.linspace(0, motion.duration, 400)
    contact = np.array(motion.task["impact"]["contact_point_swing_sole_m"])

    def curves(m):
        v = ev.at_times(m, t)
        rot = v["swing_rotation"].reshape(-1, 3, 3)  # row-major, as tasks.kick.point_state reads it
        point = v["swing_position"] + rot @ contact
        return point, v["zmp"]

    env = np.array([np.concatenate([p.T, z.T]) for p, z in map(curves, samples)])  # (S, 5, N)
    lo, hi = env.min(axis=0), env.max(axis=0)
    p, z = curves(motion)
    pc, zc = curves(centre)
    fig, axes = plt.subplots(2, 2, figsize=(11, 6.5), constrained_layout=True)
    labels = [("contact point x (cm)", 0), ("contact point z (cm)", 2), ("ZMP x (cm)", 3), ("ZMP y (cm)", 4)]
    for ax, (label, k) in zip(axes.ravel(), labels):
        ax.fill_between(t, lo[k] * 100, hi[k] * 100, color="tab:green", alpha=0.25, label="box motions (sampled)")
        ax.plot(t, np.concatenate([pc.T, zc.T])[k] * 100, "k--", lw=1, label="box centre")
        ax.plot(t, np.concatenate([p.T, z.T])[k] * 100, "tab:blue", lw=1.5, label="re-planned")
        ax.axvline(motion.duration / 2, color="grey", lw=0.5)
        ax.set_xlabel("t (s)")
        ax.set_ylabel(label)
    (x0, x1), (y0, y1) = robot.soles[motion.support]["x"], robot.soles[motion.support]["y"]
    for ax, (a, b) in ((axes[1, 0], (x0, x1)), (axes[1, 1], (y0, y1))):
        for v in (a, b):
            ax.axhline(v * 100, color="tab:red", lw=1)
    target = motion.task["impact"]["target_support_sole_m"]
    axes[0, 0].plot([motion.duration / 2], [target[0] * 100], "ro", ms=4, label="target")
    axes[0, 1].plot([motion.duration / 2], [target[2] * 100], "ro", ms=4)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("Re-planned kick inside a proven box: swing-foot contact point and ZMP (support sole frame)")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def box_table(box, before=None) -> str:
    """Markdown: each parameter's centre and bounds in degrees, before and after expansion."""
    lines = ["| parameter | centre (°) | before: lower | before: upper | after: lower | after: upper |",
             "|---|---|---|---|---|---|"]
    before = before or box
    for k, (name, i) in enumerate(zip(box.names, box.indices)):
        c = box.centre[i]
        vals = [c, c - before.lower_offset[k], c + before.upper_offset[k], c - box.lower_offset[k],
                c + box.upper_offset[k]]
        lines.append(f"| {name} | " + " | ".join(f"{math.degrees(v):.3f}" for v in vals) + " |")
    return "\n".join(lines)
