"""Kick re-planning reports: reachable ball positions (thesis Fig. 5.7), box tables (Tables 5.3/5.4),
foot trajectory and ZMP of re-planned motions with the envelope of the box's motions (Fig. 5.8)."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from safemotion.atomic import atomic_path  # noqa: E402
from safemotion.certify.certificate import Certifier  # noqa: E402
from safemotion.certify.constraints import ConstraintInfo  # noqa: E402
from safemotion.io import write_document, write_text  # noqa: E402
from safemotion.model.evaluate import Evaluator  # noqa: E402
from safemotion.replan.box import BoxCertifier, ParameterBox  # noqa: E402
from safemotion.replan.coverage import CoverageMap, coverage_map  # noqa: E402
from safemotion.replan.kick import Replanner  # noqa: E402
from safemotion.trajectory.motion import Motion  # noqa: E402


def plot_coverage(replanner: Replanner, cover: CoverageMap, path: Path) -> Path:
    """The certified coverage map: each cell green when some box is proven to re-plan all of it (shade:
    the proven contact-error bound), red when not; box centres as crosses."""
    from matplotlib.colors import ListedColormap

    fig, ax = plt.subplots(figsize=(9, 4.4), constrained_layout=True)
    extent = (cover.x[0] * 100, cover.x[-1] * 100, cover.h[0] * 100, cover.h[-1] * 100)
    shown = np.where(cover.covered, cover.bound * 1e6, np.nan)
    im = ax.imshow(
        shown,
        origin="lower",
        aspect="auto",
        cmap="Greens_r",
        vmin=0,
        vmax=cover.tolerance * 1e6,
        extent=extent,
        interpolation="nearest",
    )
    holes = np.where(cover.covered, np.nan, 1.0)
    ax.imshow(
        holes,
        origin="lower",
        aspect="auto",
        cmap=ListedColormap(["#d62728"]),
        extent=extent,
        interpolation="nearest",
    )
    fig.colorbar(im, ax=ax, label="proven bound of the contact error over the cell (µm)")
    ax.plot(
        [e.x_m * 100 for e in replanner.atlas.entries],
        [e.h_m * 100 for e in replanner.atlas.entries],
        "k+",
        ms=6,
        label="box centres",
    )
    ax.set_xlim(extent[0] - 0.2, extent[1] + 0.2)
    ax.set_ylim(extent[2] - 0.2, extent[3] + 0.2)
    ax.set_xlabel("ball distance x ahead of the support toe (cm)")
    ax.set_ylabel("impact height h (cm)")
    s = cover.summary()
    state = "no hole" if s["complete"] else f"{s['cells'] - s['covered_cells']} cells NOT covered (red)"
    ax.set_title(
        f"Certified coverage: {s['covered_cells']}/{s['cells']} cells of "
        f"{(cover.x[1] - cover.x[0]) * 1000:.1f} mm, {state} ({len(replanner.atlas.entries)} boxes)",
        fontsize=10,
    )
    ax.legend(loc="upper right", fontsize=8)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120)
    plt.close(fig)
    return path


def reachable_report(replanner: Replanner, path: Path, cover: CoverageMap | None = None) -> dict:
    """The atlas's certified coverage map (or `cover`) plotted to `path`, and its summary. An atlas
    without a map (a single box): the map of ±8 mm in x × ±5 mm in h around its boxes (h within 1 … 59 mm
    of HOAP-3's 6 cm ball) is computed; on another robot x's half-width and h's bounds × its leg ratio
    (`tasks.kick.kick_scale`), not h's: a box's reach in h does not grow with the leg (G1: ±1 mm; a
    ±13.8 mm window would triple the cells, 56 s of failed corner solves)."""
    from safemotion.tasks.kick import kick_scale

    cover = cover or replanner.atlas.coverage
    if cover is None:
        xs = [e.x_m for e in replanner.atlas.entries]
        hs = [e.h_m for e in replanner.atlas.entries]
        leg = kick_scale(replanner.robot).leg
        cover = coverage_map(
            replanner,
            (min(xs) - 0.008 * leg, max(xs) + 0.008 * leg),
            (max(min(hs) - 0.005, 0.001 * leg), min(max(hs) + 0.005, 0.059 * leg)),
        )
    plot_coverage(replanner, cover, path)
    return reachable(cover)


def reachable(cover: CoverageMap) -> dict:
    """The content of `reachable.json` (`safemotion.reachable/1`): a coverage map and its summary."""
    what = (
        "a cell is covered when some box of the atlas is proven (interval mean-value form over the cell) "
        "to hold, for every ball position of the cell, a motion whose contact point is within "
        f"{cover.tolerance * 1000:.1f} mm of the target; every motion of a box is certified by the box"
    )
    return {"coverage": cover.summary(), "what": what, "map": cover.to_dict()}


def box_envelope(robot, box: ParameterBox, support: str, contact: np.ndarray, intervals: int = 144):
    """Rigorous enclosures, for every motion of the box, of the contact point (x, z) and the ZMP (x, y)
    per interval of [0, T]: (cover (K+1,) s, lower (4, K), upper (4, K)), m, support sole frame."""
    import casadi as ca

    c = ca.DM(contact)

    def rows(model, values):
        point = values["swing_position"] + ca.mtimes(ca.reshape(values["swing_rotation"], 3, 3).T, c)
        z = values["zmp"]
        q = [point[0], point[2], z[0], z[1]]
        infos = [
            ConstraintInfo(f"{sign}{n}", "envelope", 0.01) for n in ("cx", "cz", "px", "py") for sign in "+-"
        ]
        return ca.vertcat(*[v for e in q for v in (e, -e)]), infos

    n_coefficients = box.centre.size // len(robot.leg_joints)
    bc = BoxCertifier(Certifier.build(robot, support, n_coefficients, rows=rows), box.indices, intervals, 16)
    centre = bc.centre_bounds(box.centre, tightness=0.01, decide=False)
    upper = bc.prove(
        centre, bc.slopes(box.centre, box.lower_offset, box.upper_offset), box.lower_offset, box.upper_offset
    )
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
        ax.stairs(
            hi[k] * 100,
            cover,
            baseline=lo[k] * 100,
            fill=True,
            color="tab:green",
            alpha=0.3,
            label="every motion of the box (proven)",
        )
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
    fig.suptitle(
        "Re-planned kick inside a proven box: swing-foot contact point and ZMP (support sole frame); "
        "green: interval enclosure over the whole box",
        fontsize=10,
    )
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return path


def box_table(box, before=None) -> str:
    """Markdown: each parameter's centre and bounds in degrees, before and after expansion."""
    lines = [
        "| parameter | centre (°) | before: lower | before: upper | after: lower | after: upper |",
        "|---|---|---|---|---|---|",
    ]
    before = before or box
    for k, (name, i) in enumerate(zip(box.names, box.indices)):
        c = box.centre[i]
        vals = [
            c,
            c - before.lower_offset[k],
            c + before.upper_offset[k],
            c - box.lower_offset[k],
            c + box.upper_offset[k],
        ]
        lines.append(f"| {name} | " + " | ".join(f"{math.degrees(v):.3f}" for v in vals) + " |")
    return "\n".join(lines)


def write_fast_replan(replanner: Replanner, fast, out: Path, html: bool = True) -> dict[str, Path]:
    """motion.json and, with `html`, replan.png (the motion inside its box's envelope) and the motion's
    report of a `replan.fast.FastReplan`, into `out`."""
    from safemotion.report.report import motion_plots, motion_summary, write_views

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    robot, result, box = replanner.robot, fast.result, fast.result.entry.box
    files = {"motion": fast.motion.save(out / "motion.json")}
    if html:
        files["plot"] = plot_replan(robot, box, fast.motion, fast.centre, out / "replan.png")
        plots = {"replan": files["plot"], **motion_plots(robot, fast.motion, box.certificate, out)}
        files["report"] = write_views(
            robot,
            fast.motion,
            fast.proof,
            out,
            motion_summary(fast.motion, fast.proof)
            + [
                f"re-planned    in {result.seconds * 1000:.2f} ms inside the proven box of the ball at x = "
                f"{result.entry.x_m * 100:.2f} cm, h = {result.entry.h_m * 100:.2f} cm (its bound proof "
                f"covers every motion in it), then this motion proven again in {fast.proof_s * 1000:.0f} ms "
                "(the table)"
            ],
            plots,
            captions={
                "replan": "the re-planned kick (foot path, ZMP) inside the envelope of its box's motions"
            },
        )["report"]
    return files


def write_box_page(robot, problem, result, before, after, x_cm: float, h_cm: float, out: Path) -> None:
    """centre/ (the box centre's report) and box.md (the proven box as a table) of one kick box."""
    from safemotion.report.report import write_report

    out = Path(out)
    write_report(robot, result, out / "centre")
    text = (
        f"# Feasible box around the kick x = {x_cm} cm, h = {h_cm} cm (T = {problem.task.duration_bounds[0]} "
        f"s)\n\n{box_table(after, before)}\n\nproven in {after.seconds:.1f} s; centre energy "
        f"{result.cost:.4f} J\n"
    )
    write_text(out / "box.md", text)


def write_atlas_files(replanner: Replanner, out: Path) -> tuple[Path, dict]:
    """kick_atlas.json, reachable.png and reachable.json of an atlas, into `out`: (the atlas path, the
    coverage summary)."""
    out = Path(out)
    path = replanner.atlas.save(out / "kick_atlas.json")
    reach = reachable_report(replanner, out / "reachable.png")
    write_document(out / "reachable.json", "reachable", reach)
    return path, reach["coverage"]
