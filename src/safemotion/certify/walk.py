"""Verify a whole walk of any planner (`safemotion.plan/1`, `certify.schedule`): every phase certified, the
joins between phases, the contact changes and the stance feet (`safemotion verify WALK.json`).

- Single-support phases: certified as `verify` certifies a motion on its stance sole (joints, the stance
  sole's contact wrench cone, F_z, self-collision, the swing sole's corners never below the floor).
- Double-support phases: `certify.double` (both soles fixed, the verifier's split of the wrench).
- Joins (`join` of each phase): q and its first `join` derivatives at the end of a phase equal those at the
  start of the next, to `join_tolerance` (rad, rad/s, rad/s²) — floating point, reported.
- Contact changes, from the model's forward kinematics in floating point (the floating base implied by the
  stance sole's scheduled pose): a sole lifted at a phase's start starts at its previous scheduled pose and
  clears the floor (every corner above z = 0) at the end of the phase's first knot interval; a sole that
  lands at a phase's end arrives at the pose the next phase schedules for it (position to
  `contact_tolerance` m — its height included —, orientation to `angle_tolerance` rad).
- Stance feet: a sole in contact in two consecutive phases keeps one world pose in both.
The walk is certified when every phase is and every check holds; violated when a phase's violation is
proven or a check fails; undecided otherwise. The checks come first (milliseconds); by default the phases are
then certified in time order until the verdict is known (a failed check or a violated phase: the rest are
reported unexamined), as `verify` stops refining a motion at its first proven violation; `full` judges every
phase and settles every row's sign.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from safemotion.certify.binding import required_kinds
from safemotion.certify.certificate import DEFAULT_TIGHTNESS, Certificate, certify_splines
from safemotion.certify.constraints import Safety, sole_corners
from safemotion.certify.double import NECESSARY_KINDS, bernstein_loads, certify_double, double_status
from safemotion.certify.schedule import Phase, WalkPlan
from safemotion.model.quantities import build_model
from safemotion.robot.workspace import Workspace

JOIN_TOLERANCE = 1e-6  # rad, rad/s, rad/s²: q, q̇, q̈ at a join
CONTACT_TOLERANCE_M = 1e-3  # a landing sole's position, a stance sole's drift
ANGLE_TOLERANCE_RAD = 1e-2


@dataclass
class PhaseResult:
    phase: Phase
    status: str
    certificate: Certificate
    kinds: tuple[str, ...]
    loads: np.ndarray | None = None  # double support: K on each piece, cubic Bernstein coefficients
    split: str | None = None  # double support: whose split the certificate exhibits

    def violations(self) -> list[dict]:
        """Rows proven over their limit (double support: split-independent rows only), with where (walk
        time, s) and how much (the proven excess, and as % of the row's range)."""
        cert, out = self.certificate, []
        for i, name in enumerate(cert.constraints):
            k = int(np.argmax(cert.lower[i]))
            if cert.lower[i, k] <= 0:
                continue
            necessary = self.phase.kind == "single" or cert.kinds[i] in NECESSARY_KINDS
            out.append(
                {
                    "constraint": name,
                    "kind": cert.kinds[i],
                    "t": float(self.phase.t0 + cert.at[i, k]),
                    "excess": float(cert.lower[i, k]),
                    "excess_pct": float(cert.lower[i, k] / cert.scales[i] * 100),
                    "proven": bool(necessary),
                }
            )
        return sorted(out, key=lambda r: -r["excess_pct"])

    def worst(self) -> dict:
        """The tightest row and its margin (% of its range; -inf: a bound left unrefined once the verdict
        was known)."""
        rows = self.certificate.worst()
        w = min(rows, key=lambda r: r["margin_pct"])
        return {"constraint": w["constraint"], "margin_pct": w["margin_pct"]}


@dataclass
class Check:
    """A join, contact-change or stance check between phases (floating point, against a tolerance)."""

    what: str  # "join", "lift-off", "touch-down", "stance"
    phase: int  # the phase it concerns (a join or stance: the later one)
    ok: bool
    value: float
    tolerance: float
    text: str

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class WalkVerification:
    plan: WalkPlan
    results: list[PhaseResult]
    checks: list[Check]
    tolerances: dict
    seconds: float = 0.0
    safety: Safety = field(default_factory=Safety)
    unexamined: tuple[int, ...] = ()  # phases left once a violation was proven (a fast verdict)

    @property
    def status(self) -> str:
        statuses = [r.status for r in self.results]
        if "violated" in statuses or not all(c.ok for c in self.checks):
            return "violated"
        return "undecided" if "undecided" in statuses else "certified"

    @property
    def exit_code(self) -> int:
        return {"certified": 0, "violated": 1, "undecided": 4}[self.status]

    def to_dict(self) -> dict:
        return {
            "status": self.status,
            "robot": self.plan.robot.name,
            "seconds": self.seconds,
            "safety": self.safety.to_dict(),
            "tolerances": self.tolerances,
            "phases": [
                {
                    "phase": r.phase.index,
                    "kind": r.phase.kind,
                    "t0": r.phase.t0,
                    "t1": r.phase.t1,
                    "contacts": {f: list(p) for f, p in r.phase.contacts.items()},
                    "root": r.phase.root,
                    "status": r.status,
                    "worst": {k: _json_number(v) for k, v in r.worst().items()},
                    "violations": r.violations(),
                    "kinds": list(r.kinds),
                    "seconds": r.certificate.stats.get("seconds"),
                    **({"load_fraction": r.loads.tolist(), "split": r.split} if r.loads is not None else {}),
                }
                for r in self.results
            ],
            "checks": [c.to_dict() for c in self.checks],
            "unexamined_phases": list(self.unexamined),
        }


def certify_phase(
    plan: WalkPlan, phase: Phase, safety: Safety, tightness: float, full: bool, ws
) -> PhaseResult:
    """One phase's certificate (module docstring)."""
    robot = plan.robot
    if phase.kind == "double":
        poses = {foot: phase.pose(foot) for foot in phase.contacts}
        planner = planner_loads(phase)
        cert, loads, split = certify_double(robot, phase.motion, poses, safety, tightness, ws, full, planner)
        return PhaseResult(phase, double_status(cert), cert, tuple(sorted(set(cert.kinds))), loads, split)
    kinds = required_kinds(phase.motion)
    cert = certify_splines(robot, phase.motion, kinds, None, tightness, safety, not full, ws)
    return PhaseResult(phase, cert.status, cert, kinds)


def planner_loads(phase: Phase) -> np.ndarray | None:
    """The planner's split of a double-support phase as K of its non-root foot on each piece (cubic Bernstein
    coefficients through K at s = 0, ⅓, ⅔, 1: the planner's K itself where its knots are the phase's)."""
    if phase.load is None:
        return None
    foot, spline = phase.load
    bp = np.array([float(b) for b in phase.motion.breakpoints])
    t = bp[:-1, None] + (bp[1:] - bp[:-1])[:, None] * np.array([0.0, 1 / 3, 2 / 3, 1.0])
    k = spline.scipy(np.clip(t, 0.0, phase.motion.duration))
    return bernstein_loads(1 - k if foot == phase.root else k)


def sole_in_world(plan: WalkPlan, phase: Phase, t: float, ws: Workspace) -> tuple[np.ndarray, np.ndarray]:
    """(4×4 world ← swing sole, its four corners' heights (m)) at phase time t of a single-support phase."""
    robot = plan.robot
    model = ws.cached(("certify.walk.model", phase.root), lambda: build_model(robot, phase.root))
    q, dq, ddq = (phase.motion.evaluate([t], d)[0] for d in (0, 1, 2))
    out = dict(zip(model.names, model.pointwise(q, dq, ddq)))
    rel = np.eye(4)
    rel[:3, :3] = np.asarray(out["swing_rotation"]).reshape(3, 3)
    rel[:3, 3] = np.asarray(out["swing_position"]).ravel()
    world = phase.pose(phase.root) @ rel
    corners = sole_corners(robot, model.swing).values()
    heights = np.array([(world @ [cx, cy, 0, 1])[2] for cx, cy in corners])
    return world, heights


def pose_error(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """(distance (m), rotation angle (rad)) between two 4×4 poses."""
    r = a[:3, :3].T @ b[:3, :3]
    angle = float(np.arccos(np.clip((np.trace(r) - 1) / 2, -1.0, 1.0)))
    return float(np.linalg.norm(a[:3, 3] - b[:3, 3])), angle


def join_checks(plan: WalkPlan, tol: float) -> list[Check]:
    out = []
    for prev, cur in zip(plan.phases, plan.phases[1:]):
        for d in range(cur.join + 1):
            end = prev.motion.evaluate([prev.motion.duration], d)[0]
            start = cur.motion.evaluate([0.0], d)[0]
            gap = float(np.max(np.abs(end - start)))
            j = int(np.argmax(np.abs(end - start)))
            name = ("q", "q̇", "q̈")[d]
            out.append(
                Check(
                    "join",
                    cur.index,
                    gap <= tol,
                    gap,
                    tol,
                    f"{name} jumps by {gap:.3g} at t = {cur.t0:.4f} s ({cur.motion.joints[j]})",
                )
            )
    return out


def stance_checks(plan: WalkPlan, tol: float, angle_tol: float) -> list[Check]:
    out = []
    for prev, cur in zip(plan.phases, plan.phases[1:]):
        for foot in sorted(set(prev.contacts) & set(cur.contacts)):
            dist, angle = pose_error(prev.pose(foot), cur.pose(foot))
            ok = dist <= tol and angle <= angle_tol
            out.append(
                Check(
                    "stance",
                    cur.index,
                    ok,
                    dist,
                    tol,
                    f"{foot} sole in contact in phases {prev.index} and {cur.index}: moves "
                    f"{dist * 1000:.3g} mm, "
                    f"turns {angle:.3g} rad at t = {cur.t0:.4f} s",
                )
            )
    return out


def contact_checks(plan: WalkPlan, tol: float, angle_tol: float, ws: Workspace) -> list[Check]:
    """Lift-off and touch-down of every single-support phase (module docstring)."""
    out, phases = [], plan.phases
    for i, ph in enumerate(phases):
        if ph.kind != "single":
            continue
        swing = "left" if ph.root == "right" else "right"
        if i > 0 and swing in phases[i - 1].contacts:
            world, _ = sole_in_world(plan, ph, 0.0, ws)
            dist, angle = pose_error(world, phases[i - 1].pose(swing))
            out.append(
                Check(
                    "lift-off",
                    i,
                    dist <= tol and angle <= angle_tol,
                    dist,
                    tol,
                    f"{swing} sole starts {dist * 1000:.3g} mm, {angle:.3g} rad from its pose of "
                    f"phase {i - 1}",
                )
            )
            h = float(ph.motion.breakpoints[1])
            _, heights = sole_in_world(plan, ph, h, ws)
            out.append(
                Check(
                    "lift-off",
                    i,
                    bool(np.min(heights) > 0),
                    float(np.min(heights)),
                    0.0,
                    f"{swing} sole's lowest corner {np.min(heights) * 1000:.3g} mm above the floor at the "
                    "end of "
                    f"the first knot interval (t = {ph.t0 + h:.4f} s)",
                )
            )
        if i + 1 < len(phases) and swing in phases[i + 1].contacts:
            world, _ = sole_in_world(plan, ph, ph.motion.duration, ws)
            target = phases[i + 1].pose(swing)
            dist, angle = pose_error(world, target)
            dz = world[2, 3]
            out.append(
                Check(
                    "touch-down",
                    i,
                    dist <= tol and angle <= angle_tol,
                    dist,
                    tol,
                    f"{swing} sole lands {dist * 1000:.3g} mm ({dz * 1000:+.3g} mm in height), "
                    f"{angle:.3g} rad from "
                    f"its pose of phase {i + 1} at t = {ph.t1:.4f} s",
                )
            )
    return out


def verify_plan(
    plan: WalkPlan,
    *,
    safety: Safety = Safety(),
    tightness: float = DEFAULT_TIGHTNESS,
    full: bool = False,
    join_tolerance: float = JOIN_TOLERANCE,
    contact_tolerance: float = CONTACT_TOLERANCE_M,
    angle_tolerance: float = ANGLE_TOLERANCE_RAD,
    workspace: Workspace | None = None,
) -> WalkVerification:
    """Every join, contact change and stance checked, then the phases certified in time order (module
    docstring) until the walk's verdict is known — a check failed or a phase is proven violated: the rest
    are left unexamined — or, with `full`, every phase, every row's sign settled even after a violation."""
    start = time.perf_counter()
    ws = Workspace.of(plan.robot, workspace)
    checks = (
        join_checks(plan, join_tolerance)
        + contact_checks(plan, contact_tolerance, angle_tolerance, ws)
        + stance_checks(plan, contact_tolerance, angle_tolerance)
    )
    results = []
    for ph in plan.phases:
        if not full and (not all(c.ok for c in checks) or any(r.status == "violated" for r in results)):
            break
        results.append(certify_phase(plan, ph, safety, tightness, full, ws))
    unexamined = tuple(ph.index for ph in plan.phases[len(results) :])
    tolerances = {"join": join_tolerance, "contact_m": contact_tolerance, "angle_rad": angle_tolerance}
    seconds = time.perf_counter() - start
    return WalkVerification(plan, results, checks, tolerances, seconds, safety, unexamined)


def _json_number(v):
    """A float JSON can hold ("inf", "-inf", "nan" as strings, as `io.write_document` writes them)."""
    if isinstance(v, float) and not np.isfinite(v):
        return "nan" if np.isnan(v) else ("inf" if v > 0 else "-inf")
    return v


def _margin(pct: float) -> str:
    """A margin (%) for the table; an unbounded one is a bound left unrefined once the verdict was known."""
    return f"{pct:>15.3f}" if np.isfinite(pct) else f"{'unbounded':>15}"


def report_lines(v: WalkVerification, top: int = 3) -> list[str]:
    """The text report: phase by phase, the failed checks, the whole walk's verdict."""
    lines = [
        f"{'phase':>5} {'kind':<7}{'t0 (s)':>8}{'t1 (s)':>8}  {'contacts':<12}{'verdict':<11}"
        f"{'worst margin %':>15}  worst row"
    ]
    for r in v.results:
        w = r.worst()
        lines.append(
            f"{r.phase.index:>5} {r.phase.kind:<7}{r.phase.t0:>8.3f}{r.phase.t1:>8.3f}  "
            f"{'+'.join(sorted(r.phase.contacts)):<12}{r.status.upper():<11}{_margin(w['margin_pct'])}  "
            f"{w['constraint']}" + (f" ({r.split} split)" if r.split else "")
        )
        for row in r.violations()[:top]:
            what = "VIOLATION" if row["proven"] else "split fails"
            lines.append(
                f"{'':>7}{what}: {row['constraint']} over its limit by {row['excess']:.4g} "
                f"({row['excess_pct']:.3g} % of range) at t = {row['t']:.4f} s"
            )
    if v.unexamined:
        lines.append(
            f"{'':>7}phases {v.unexamined[0]}–{v.unexamined[-1]} not examined: the walk is violated "
            "already (--full judges every phase)"
        )
    failed = [c for c in v.checks if not c.ok]
    lines.append(
        f"\n{len(v.checks)} join / contact / stance checks (tolerances: joins {v.tolerances['join']:g}, "
        f"contacts {v.tolerances['contact_m'] * 1000:g} mm, {v.tolerances['angle_rad']:g} rad): "
        f"{len(failed)} failed"
    )
    lines += [f"  {c.what} (phase {c.phase}): {c.text}" for c in failed]
    counts = {s: sum(r.status == s for r in v.results) for s in ("certified", "violated", "undecided")}
    lines.append(
        f"\nwalk of {len(v.plan.phases)} phases, {v.plan.phases[-1].t1 - v.plan.phases[0].t0:.3f} s, robot "
        f"{v.plan.robot.name}: {v.status.upper()} ({counts['certified']} phases certified, "
        f"{counts['violated']} "
        f"violated, {counts['undecided']} undecided, {len(v.unexamined)} not examined; safety "
        f"{v.safety.to_text()}; {v.seconds:.2f} s)"
    )
    return lines
