"""report.html of any planner's walk (`safemotion.plan/1`; ours, `safemotion.walk/1`, converted): every
phase verified (`certify.walk.verify_plan`, every phase judged), the robot walking in 3D on its contact
schedule, each scheduled sole drawn where it stands, and every violation marked where and when it happens —
a red sphere (a row proven over its limit) or an orange one (double support: the verifier's split fails
there, nothing proven) on the sole it concerns at that instant — with the phase, join and contact tables.
World: the document's (x forward, y left, m)."""

from __future__ import annotations

import html
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from safemotion.certify.walk import WalkVerification, report_lines
from safemotion.report.html_report import COLOURS, animate_walk
from safemotion.report.page import facts, write_page
from safemotion.report.viewer3d import Placed, Scene3D, base_placement, planar
from safemotion.robot.load import Robot
from safemotion.tasks.postures import sole_polygon

VIOLATION_COLOURS = {True: 0xD62728, False: 0xFF7F0E}  # proven / the verifier's split fails (undecided)


@dataclass(frozen=True)
class _Joints:
    """q(t) of a phase's splines, in the robot's leg joint order (what `Scene3D.animate` reads)."""

    motion: object  # SplineMotion, for_robot

    def q(self, t) -> np.ndarray:
        return self.motion.evaluate(t, 0)


@dataclass(frozen=True)
class _Track:
    support: str
    duration: float
    trajectory: _Joints
    task: dict | None = None


def _pieces(robot: Robot, checked: WalkVerification) -> list[Placed]:
    """Each phase on its root sole's scheduled pose, the clip starting with the first phase."""
    out, start = [], checked.plan.phases[0].t0
    for ph in checked.plan.phases:
        track = _Track(ph.motion.support, ph.t1 - ph.t0, _Joints(ph.motion.for_robot(robot)))
        out.append(Placed(track, np.asarray(ph.contacts[ph.motion.support], float), ph.t0 - start))
    return out


def sole_at(robot: Robot, piece: Placed, t: float, foot: str) -> np.ndarray:
    """World position (m) of `foot`'s sole frame at clip time `t` (s) within `piece`."""
    model = robot.pin_model
    data = model.createData()
    q = pin.neutral(model)
    idx = [model.joints[model.getJointId(j)].idx_q for j in robot.leg_joints]
    q[idx] = piece.motion.trajectory.q(np.array([min(max(t - piece.t0, 0.0), piece.motion.duration)]))[0]
    q[:7] = pin.SE3ToXYZQUAT(base_placement(robot, data, q, piece))
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[model.getFrameId(robot.sole_frame(foot))].translation.copy()


def plan_scene(robot: Robot, checked: WalkVerification) -> tuple[Scene3D, list[dict]]:
    """The 3D scene and the violations marked in it (each with its phase and sole)."""
    scene = Scene3D(robot)
    pieces = _pieces(robot, checked)
    seen = set()
    for ph in checked.plan.phases:
        for foot, pose in ph.contacts.items():
            key = (foot, *np.round(pose, 6))
            if key not in seen:
                seen.add(key)
                corners = sole_polygon(robot, foot)
                world = np.array([planar(pose).act(np.r_[c, 0.0])[:2] for c in corners])
                scene.outline(f"sole{len(seen)}", world, COLOURS[foot])
    marked = []
    for r in checked.results:
        piece = pieces[r.phase.index]
        swing = [f for f in ("right", "left") if f not in r.phase.contacts]
        for k, v in enumerate(r.violations()):
            foot = swing[0] if swing else r.phase.motion.support
            where = sole_at(robot, piece, v["t"] - checked.plan.phases[0].t0, foot)
            scene.sphere(
                f"violation{r.phase.index}_{k}", where, 0.012 * scene.size, VIOLATION_COLOURS[v["proven"]]
            )
            marked.append({**v, "phase": r.phase.index, "foot": foot, "at_m": where.tolist()})
    animate_walk(scene, pieces, None)
    return scene, marked


def _table(head: list[str], rows: list[list]) -> str:
    cells = "".join(f"<th>{html.escape(h)}</th>" for h in head)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>" for r in rows)
    return f'<table class="facts"><tr>{cells}</tr>{body}</table>'


def write_plan_report(robot: Robot, checked: WalkVerification, out: str | Path) -> dict[str, Path]:
    """report.html of the verified walk `checked` into `out`."""
    scene, marked = plan_scene(robot, checked)
    phases = [
        [
            r.phase.index,
            r.phase.kind,
            f"{r.phase.t0:.3f}–{r.phase.t1:.3f}",
            "+".join(r.phase.contacts),
            r.status,
            f"{r.worst()['margin_pct']:.3f}",
            r.worst()["constraint"],
        ]
        for r in checked.results
    ]
    violations = [
        [
            v["phase"],
            f"{v['t']:.4f}",
            v["constraint"],
            f"{v['excess_pct']:.2f}",
            "proven" if v["proven"] else "the verifier's split fails (undecided)",
            v["foot"],
        ]
        for v in marked
    ]
    checks = [
        [c.what, c.phase, "ok" if c.ok else "FAILED", f"{c.value:.3g}", f"{c.tolerance:.3g}", c.text]
        for c in checked.checks
    ]
    rows = [
        ("verdict", checked.status.upper()),
        (
            "3D view",
            f"{scene.duration:.2f} s of walking at real time; outlines: each scheduled sole (red right, "
            "blue left); spheres: violations where and when they happen (red proven, orange: the split "
            "fails)",
        ),
    ]
    sections = [
        ("Summary", "<pre>" + html.escape("\n".join(report_lines(checked))) + "</pre>" + facts(rows)),
        (
            "Phases",
            _table(["#", "kind", "t (s)", "contacts", "verdict", "worst margin %", "worst row"], phases),
        ),
        ("Violations", _table(["phase", "t (s)", "constraint", "excess %", "", "sole"], violations)),
        ("Joins, contacts, stance", _table(["check", "phase", "", "value", "tolerance", "what"], checks)),
    ]
    title = f"walk of {len(checked.plan.phases)} phases — {robot.name}: {checked.status}"
    return {"report": write_page(Path(out) / "report.html", title, scene.page(title, 1.0), sections)}
