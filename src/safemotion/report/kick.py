"""Kick re-planning reports: reachable ball positions (thesis Fig. 5.7), box tables (Tables 5.3/5.4),
foot trajectory and ZMP of re-planned motions with the envelope of the box's motions (Fig. 5.8)."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from safemotion.certify.certificate import Certifier  # noqa: E402
from safemotion.certify.constraints import ConstraintInfo  # noqa: E402
from safemotion.model.evaluate import Evaluator  # noqa: E402
from safemotion.replan.box import BoxCertifier, ParameterBox  # noqa: E402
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


def reachable_report(replanner: Replanner, path: Path) -> dict:
    """Reachable set on a 1 mm grid (x ∈ [−2, 6] cm, h ∈ [1, 4.5] cm) plotted to `path`, and its ranges
    at h = 3 cm and at x = 1 cm (m)."""
    xs, hs = np.arange(-0.02, 0.0601, 0.001), np.arange(0.010, 0.0451, 0.001)
    mask = reachable_set(replanner, xs, hs)
    plot_reachable(replanner, xs, hs, mask, path)
    at_h3 = ranges(xs, mask[int(np.argmin(np.abs(hs - 0.03)))])
    at_x1 = ranges(hs, mask[:, int(np.argmin(np.abs(xs - 0.01)))])
    return {"x_ranges_at_h_3cm_m": at_h3, "h_ranges_at_x_1cm_m": at_x1, "grid_step_m": 0.001}


def box_envelope(robot, box: ParameterBox, support: str, contact: np.ndarray, intervals: int = 144):
    """Rigorous enclosures, for every motion of the box, of the contact point (x, z) and the ZMP (x, y)
    per interval of [0, T]: (cover (K+1,) s, lower (4, K), upper (4, K)), m, support sole frame."""
    import casadi as ca

    c = ca.DM(contact)

    def rows(model, values):
        point = values["swing_position"] + ca.mtimes(ca.reshape(values["swing_rotation"], 3, 3).T, c)
        z = values["zmp"]
        q = [point[0], point[2], z[0], z[1]]
        infos = [ConstraintInfo(f"{sign}{n}", "envelope", 0.01) for n in ("cx", "cz", "px", "py") for sign in "+-"]
        return ca.vertcat(*[v for e in q for v in (e, -e)]), infos

    n_coefficients = box.centre.size // len(robot.leg_joints)
    bc = BoxCertifier(Certifier.build(robot, support, n_coefficients, rows=rows), box.indices, intervals, 16)
    centre = bc.centre_bounds(box.centre, tightness=0.01, decide=False)
    upper = bc.prove(centre, bc.slopes(box.centre, box.lower_offset, box.upper_offset), box.lower_offset,
                     box.upper_offset)
    return centre.cover, -upper[1::2], upper[0::2]


def plot_replan(robot, box: ParameterBox, motion: Motion, centre: Motion, path: Path) -> Path:
    """Swing-foot contact point (x, z) and ZMP (x, y) over time: the re-planned motion, the box centre,
    and the rigorous envelope of every motion in the box (interval bounds per interval, `box_envelope`)."""
    ev = Evaluator.build(robot, motion.support)
    t = np.linspace(0, motion.duration, 400)
    contact = np.array(motion.task["impact"]["contact_point_swing_sole_m"])

    def curves(m):
        v = ev.at_times(m, t)
        rot = v["swing_rotation"].reshape(-1, 3, 3)  # row-major, as tasks.kick.point_state reads it
        point = v["swing_position"] + rot @ contact
        return np.stack([point[:, 0], point[:, 2], v["zmp"][:, 0], v["zmp"][:, 1]])

    cover, lo, hi = box_envelope(robot, box, motion.support, contact)
    mine, mid = curves(motion), curves(centre)
    fig, axes = plt.subplots(2, 2, figsize=(11, 6.5), constrained_layout=True)
    labels = ["contact point x (cm)", "contact point z (cm)", "ZMP x (cm)", "ZMP y (cm)"]
    for k, (ax, label) in enumerate(zip(axes.ravel(), labels)):
        ax.stairs(hi[k] * 100, cover, baseline=lo[k] * 100, fill=True, color="tab:green", alpha=0.3,
                  label="every motion of the box (proven)")
        ax.plot(t, mid[k] * 100, "k--", lw=1, label="box centre")
        ax.plot(t, mine[k] * 100, "tab:blue", lw=1.5, label="re-planned")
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
    fig.suptitle("Re-planned kick inside a proven box: swing-foot contact point and ZMP (support sole frame); "
                 "green: interval enclosure over the whole box", fontsize=10)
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
