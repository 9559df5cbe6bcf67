"""A walk of any planner (safemotion.plan/1): schedule errors, Crocoddyl's Talos walk judged phase by phase
and each verdict confirmed by Pinocchio at many instants, a double-support phase whose ZMP leaves both soles,
and our own walk certified whole."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest

from reference import pinocchio_dynamics, sole_points
from safemotion.certify.constraints import CHAIN_POSITION_M, GROUND_TOLERANCE, Safety, cone_rows, sole_corners
from safemotion.certify.schedule import parse_plan
from safemotion.certify.walk import verify_plan
from safemotion.cli.app import main
from safemotion.errors import InvalidInput
from safemotion.interop.crocoddyl import from_crocoddyl
from safemotion.robot.workspace import Workspace
from test_documents import assert_valid

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).parent / "data"
# Crocoddyl's bipedal_walk_ubound Talos walk, its phases 4-6 (2.7-4.35 s): double, single (left), double; on
# the robot it planned for (talos_legs.urdf: example-robot-data's talos_legs, legs only, 48.7 kg; mu 0.7)
CROCODDYL = DATA / "crocoddyl_talos_walk.json"
RAW = DATA / "crocoddyl_talos_walk_raw.json"  # benchmarks/compare/crocoddyl_walk.py's output, cut there
H = 0.03  # Crocoddyl's knot interval (s)


@pytest.fixture(scope="module")
def document() -> dict:
    return json.loads(CROCODDYL.read_text())


@pytest.fixture(scope="module")
def crocoddyl(document):
    plan = parse_plan(document, CROCODDYL)
    return plan, verify_plan(plan, full=True)


def test_the_shipped_walk_is_the_converters_output_and_valid(document):
    assert_valid(CROCODDYL, "plan")
    converted = from_crocoddyl(json.loads(RAW.read_text()))
    assert [p["contacts"] for p in converted["phases"]] == [p["contacts"] for p in document["phases"]]
    for a, b in zip(converted["phases"], document["phases"]):
        assert a["t0"] == b["t0"] and a["t1"] == b["t1"] and a.get("join") == b.get("join")
        for sa, sb in zip(a["splines"], b["splines"]):
            assert np.array_equal(sa["coefficients"], sb["coefficients"])


def _broken(document, edit) -> dict:
    d = copy.deepcopy(document)
    edit(d)
    return d


@pytest.mark.parametrize(
    "edit, words",
    [
        (lambda d: d["phases"][1].update(t0=0.25), ["phase 1 overlaps phase 0", "0.25"]),
        (lambda d: d["phases"][1].update(t0=3.05), ["phase 1 leaves a gap after phase 0", "3.05"]),
        (
            lambda d: d["phases"][1].update(contacts={"hand_left": {"x": 0, "y": 0, "yaw": 0}}),
            ["phase 1 names sole 'hand_left'", "not a sole of robot 'talos_legs'", "left_sole_link"],
        ),
        (
            lambda d: d["phases"][2]["splines"][3]["coefficients"].__setitem__(2, float("nan")),
            ["phase 2", "coefficients[2] must be a finite number", "nan"],
        ),
        (lambda d: d["joints"].__setitem__(0, "arm_left_1_joint"), ["phase 0", "'arm_left_1_joint'"]),
        (lambda d: d["phases"][0].update(contacts={}), ["phase 0", "one or two soles"]),
        (lambda d: d.pop("joints"), ["phase 0", "'joints' must list the joint names"]),
        (lambda d: d["phases"][0].update(t1=3.1), ["phase 0", "splines end at 0.29999", "t1 − t0 = 0.40000"]),
        (lambda d: d["phases"][1].update(join=3), ["phase 1", "join must be 2, 1, 0 or -1", "3"]),
        (
            lambda d: d["phases"][1].update(load={"sole": "left", **d["phases"][1]["splines"][0]}),
            ["phase 1", "'load' is a double-support phase's split", "1 sole(s) in contact"],
        ),
        (
            lambda d: d["phases"][0].update(load={"sole": "hand", **d["phases"][0]["splines"][0]}),
            ["phase 0: its load names sole 'hand'", "not a sole of robot 'talos_legs'"],
        ),
        (lambda d: d["phases"][0]["contacts"]["left"].update(yaw="north"), ["phase 0", "yaw", "'north'"]),
    ],
)
def test_a_bad_schedule_is_named(document, edit, words):
    with pytest.raises(InvalidInput) as err:
        parse_plan(_broken(document, edit), CROCODDYL)
    assert all(w in str(err.value) for w in words), str(err.value)


def test_the_cli_exits_3_on_a_gap(document, tmp_path, capsys):
    path = tmp_path / "gap.json"
    gap = _broken(document, lambda d: d["phases"][2].update(t0=4.10))
    gap["robot"]["urdf"] = str(DATA / gap["robot"]["urdf"])
    path.write_text(json.dumps(gap))
    assert main(["verify", str(path)]) == 3
    err = capsys.readouterr().err
    assert "phase 2 leaves a gap after phase 1" in err and "Traceback" not in err


def _sample(phase, t):
    return tuple(phase.motion.evaluate(t, d) for d in (0, 1, 2))


def test_our_model_of_crocoddyls_robot_gives_its_torques(crocoddyl):
    """At every single-support knot, Pinocchio's RNEA of the document's robot with Crocoddyl's own q, v and
    accelerations gives Crocoddyl's torques `us` (within 1 N·m mid-phase: the robot is the one it planned
    for; near a contact change its stance foot's velocity feedback adds a few N·m)."""
    plan, _ = crocoddyl
    raw, robot = json.loads(RAW.read_text()), plan.robot
    index = raw["q_index"]
    q_at = [index[j] for j in robot.leg_joints]
    v_at = [index[j] - 1 for j in robot.leg_joints]
    worst, start = 0.0, 0
    for k, contacts in enumerate(raw["contacts"]):
        start = k if k and contacts != raw["contacts"][k - 1] else start  # the phase's first knot
        if len(contacts) != 1 or not 3 <= k - start <= 30:
            continue
        x, a = np.asarray(raw["xs"][k]), np.asarray(raw["a"][k])
        tau, _ = pinocchio_dynamics(robot, contacts[0], x[q_at], x[19:][v_at], a[v_at])
        us = np.asarray(raw["us"][k])[[index[j] - 7 for j in robot.leg_joints]]
        worst = max(worst, float(np.max(np.abs(tau - us))))
    assert 0 < worst < 1.0


def test_crocoddyl_single_support_is_violated_at_lift_off_and_pinocchio_agrees(crocoddyl):
    """Phase 1 (on the left sole): the contact wrench cone's yaw rows proven violated within the first knot
    interval; Pinocchio's RNEA at 400 instants there exhibits the same row over its limit."""
    plan, checked = crocoddyl
    result = checked.results[1]
    assert result.status == "violated" and result.phase.kind == "single"
    yaw = [r for r in result.violations() if r["constraint"].startswith("cone_yaw")]
    assert yaw and all(r["proven"] for r in yaw)
    robot, phase = plan.robot, result.phase
    worst = max(yaw, key=lambda r: r["excess_pct"])
    assert worst["t"] - phase.t0 < H and 10 < worst["excess_pct"] < 40
    t = np.linspace(0, H, 400)
    q, dq, ddq = _sample(phase, t)
    values = []
    for k in range(t.size):
        _, wrench = pinocchio_dynamics(robot, "left", q[k], dq[k], ddq[k])
        rows = {n: e for e, n, _ in cone_rows(wrench, robot.soles["left"], robot.mu)}
        values.append(rows[worst["constraint"]])
    assert max(values) >= 0.99 * worst["excess"] > 0  # exhibited at a point, as large as proven
    assert checked.status == "violated" and checked.exit_code == 1


def test_crocoddyl_lands_high_and_the_floor_rows_agree(crocoddyl):
    """The right sole starts 2.5 mm below the floor (the left, its stance, landed that high) and lands 5.8 mm
    above its scheduled pose (the example never brings it down): both contact checks fail; every floor row's
    verdict in phase 1 agrees with Pinocchio's forward kinematics at 2001 instants."""
    plan, checked = crocoddyl
    down = [c for c in checked.checks if c.what == "touch-down" and c.phase == 1]
    assert len(down) == 1 and not down[0].ok and 0.005 < down[0].value < 0.007
    up = [c for c in checked.checks if c.what == "lift-off" and c.phase == 1]
    assert len(up) == 2 and not up[0].ok and 0.002 < up[0].value < 0.003
    floor = [r for r in checked.results[1].violations() if r["constraint"].startswith("floor")]
    assert floor and all(r["t"] - plan.phases[1].t0 < H for r in floor)
    result, phase = checked.results[1], plan.phases[1]
    t = np.linspace(0, phase.motion.duration, 2001)
    q = phase.motion.evaluate(t)
    cert = result.certificate
    for name, (cx, cy) in sole_corners(plan.robot, "right").items():
        z = sole_points(plan.robot, "left", q, [cx, cy, 0.0])[:, 2]
        i = cert.constraints.index(f"floor[{name}]")
        proven = cert.lower[i].max() > 0
        if proven:
            assert np.min(z) < -GROUND_TOLERANCE
        if cert.upper[i].max() <= 0:
            assert np.min(z) >= -GROUND_TOLERANCE


def test_crocoddyl_double_support_is_judged_and_pinocchio_agrees(crocoddyl):
    """Both double-support phases get a verdict; each proven split-independent violation is exhibited by
    Pinocchio: the closed chain (the landed foot 6 mm high) or the total wrench (friction, ZMP)."""
    plan, checked = crocoddyl
    for i in (0, 2):
        result = checked.results[i]
        assert result.phase.kind == "double" and result.status == "violated"
        proven = [r for r in result.violations() if r["proven"]]
        assert proven
        phase, robot = result.phase, plan.robot
        other = "left" if phase.root == "right" else "right"
        for row in proven[:3]:
            t = np.clip(
                np.linspace(row["t"] - phase.t0 - 0.01, row["t"] - phase.t0 + 0.01, 201),
                0,
                phase.motion.duration,
            )
            q, dq, ddq = _sample(phase, t)
            if row["kind"] == "chain" and row["constraint"] == "chain_position":
                rel = np.linalg.inv(phase.pose(phase.root)) @ phase.pose(other)
                p = sole_points(robot, phase.root, q, [0.0, 0.0, 0.0])
                assert np.max(np.linalg.norm(p - rel[:3, 3], axis=1)) > CHAIN_POSITION_M
            elif row["constraint"] == "friction_total":
                w = np.array([pinocchio_dynamics(robot, phase.root, *s)[1] for s in zip(q, dq, ddq)])
                assert np.max(w[:, 0] ** 2 + w[:, 1] ** 2 - robot.mu**2 * w[:, 2] ** 2) > 0
            elif row["constraint"].startswith("zmp_hull"):
                w = np.array([pinocchio_dynamics(robot, phase.root, *s)[1] for s in zip(q, dq, ddq)])
                zmp = np.stack([-w[:, 4] / w[:, 2], w[:, 3] / w[:, 2]], axis=1)
                outside = [_outside(robot, phase, other, z) for z, fz in zip(zmp, w[:, 2])]
                assert max(outside) > 0 or np.min(w[:, 2]) <= 0
    assert all(r.status != "undecided" for r in checked.results)


def _outside(robot, phase, other, zmp) -> float:
    """How far (m) a point of the root sole's plane is outside the convex hull of both soles (≤ 0: inside),
    by scipy's Qhull on the soles' corners placed from the schedule's (x, y, yaw)."""
    from scipy.spatial import ConvexHull

    x0, y0, yaw0 = phase.contacts[phase.root]
    corners = []
    for foot in (phase.root, other):
        x, y, yaw = phase.contacts[foot]
        c, s = np.cos(yaw - yaw0), np.sin(yaw - yaw0)
        dx, dy = (
            np.cos(-yaw0) * (x - x0) - np.sin(-yaw0) * (y - y0),
            np.sin(-yaw0) * (x - x0) + np.cos(-yaw0) * (y - y0),
        )
        for cx in robot.soles[foot]["x"]:
            for cy in robot.soles[foot]["y"]:
                corners.append([dx + c * cx - s * cy, dy + s * cx + c * cy])
    eq = ConvexHull(np.array(corners)).equations  # unit normal · p + offset ≤ 0 inside
    return float(np.max(eq[:, :2] @ zmp + eq[:, 2]))


OURS = (
    DATA / "walk_hoap3_four_steps.json"
)  # `safemotion walk examples/scene_obstacles.json`, its first 4 steps
LIBRARY_SAFETY = Safety(tau=0.10, cop_m=0.005)  # what the library's motions were certified with


@pytest.fixture(scope="module")
def ours() -> dict:
    from safemotion.interop.ours import from_walk

    return from_walk(json.loads(OURS.read_text()))


def test_our_walk_is_certified_whole(ours, tmp_path, capsys):
    """Four steps (swing, transfer, …): every phase certified against the library's own safety margins (the
    transfers with the verifier's split, not the ramp they were planned with), every join and contact
    change within tolerance; `safemotion verify` of the walk file itself (safemotion.walk/1) exits 0."""
    assert ours["safety"] == LIBRARY_SAFETY.to_dict()
    from safemotion.io import write_document

    path = write_document(tmp_path / "walk.json", "plan", ours)
    assert_valid(path, "plan")
    assert main(["verify", str(OURS), "--json"]) == 0  # the walk's own safety: its library's
    report = json.loads(capsys.readouterr().out)
    assert report["status"] == "certified" and report["safety"] == LIBRARY_SAFETY.to_dict()
    assert [p["status"] for p in report["phases"]] == ["certified"] * 8
    assert [p["kind"] for p in report["phases"]] == ["single", "double"] * 4
    assert report["checks"] and all(c["ok"] for c in report["checks"])
    assert {c["what"] for c in report["checks"]} == {"join", "lift-off", "touch-down", "stance"}
    assert parse_plan(json.loads(path.read_text())).phases[-1].t1 == pytest.approx(report["phases"][-1]["t1"])


def test_the_split_search_finds_a_witness_the_first_split_misses(ours, monkeypatch):
    """The 4th transfer: its planner's own split (the load ramp, in the walk document) certifies it. Without
    it, with K from the ZMP's projection alone a knee torque exceeds its shrunk limit (the phase undecided,
    never violated: another split may exist); the search exhibits one that certifies it."""
    from safemotion.certify import double

    d = copy.deepcopy(ours)
    d["phases"] = d["phases"][6:8]
    assert d["phases"][1]["load"]["sole"] in ("left", "right")  # the planner's split: first, its own
    with_planner = verify_plan(parse_plan(d), safety=LIBRARY_SAFETY).results[1]
    assert with_planner.status == "certified" and with_planner.split == "planner's"
    del d["phases"][1]["load"]  # the verifier's own
    plan = parse_plan(d)
    ws = Workspace(plan.robot)
    monkeypatch.setattr(double, "split_search", lambda run, loads, witnesses=(): loads)
    first = verify_plan(plan, safety=LIBRARY_SAFETY, workspace=ws).results[1]
    assert first.status == "undecided" and not [r for r in first.violations() if r["proven"]]
    assert any(r["kind"] == "tau" for r in first.violations())
    monkeypatch.undo()
    found = verify_plan(plan, safety=LIBRARY_SAFETY, workspace=ws).results[1]
    assert found.status == "certified" and not np.array_equal(found.loads, first.loads)
    assert np.all((0 <= found.loads) & (found.loads <= 1)) and found.split == "verifier's"


def test_a_double_support_phase_whose_zmp_leaves_both_soles_is_violated(ours):
    """Our first transfer played twice as fast: the ZMP leaves the convex hull of the two soles (a violation
    whatever the split); Pinocchio's ZMP at 400 instants is outside it too."""
    d = copy.deepcopy(ours)
    phase = d["phases"][1]
    del phase["load"]  # its planner's split, for the motion at its own pace
    for s in phase["splines"].values():
        s["knots"] = [k * 0.5 for k in s["knots"]]
    phase.update(t0=0.0, t1=phase["splines"][next(iter(phase["splines"]))]["knots"][-1])
    d["phases"] = [phase]
    plan = parse_plan(d)
    result = verify_plan(plan).results[0]
    assert result.status == "violated"
    hull = [r for r in result.violations() if r["constraint"].startswith("zmp_hull") and r["proven"]]
    assert hull and hull[0]["excess"] > 0.05  # m outside
    ph, robot = plan.phases[0], plan.robot
    other = "left" if ph.root == "right" else "right"
    t = np.linspace(0, ph.motion.duration, 400)
    q, dq, ddq = _sample(ph, t)
    w = np.array([pinocchio_dynamics(robot, ph.root, *s)[1] for s in zip(q, dq, ddq)])
    assert np.all(w[:, 2] > 0)
    zmp = np.stack([-w[:, 4] / w[:, 2], w[:, 3] / w[:, 2]], axis=1)
    outside = max(_outside(robot, ph, other, z) for z in zmp)
    assert outside > 0.5 * hull[0]["excess"]


def test_csv_angles_at_a_rate_become_a_walk(document, tmp_path, capsys):
    """Crocoddyl's knot angles written as a CSV at 1/0.03 Hz with its schedule: the document's splines pass
    through every sample and join C² (q, q̇, q̈) at the phase boundaries."""
    from safemotion.interop.csv_angles import from_csv

    raw = json.loads(RAW.read_text())
    joints, index = raw["joints"], raw["q_index"]
    q = np.asarray(raw["xs"])[:, [index[j] for j in joints]]
    path = tmp_path / "angles.csv"
    path.write_text(",".join(joints) + "\n" + "\n".join(",".join(repr(float(v)) for v in row) for row in q))
    start = document["phases"][0]["t0"]  # the CSV's t = 0
    schedule = [
        {"t0": p["t0"] - start, "t1": p["t1"] - start, "contacts": p["contacts"]} for p in document["phases"]
    ]
    converted = from_csv(path, 1 / 0.03, schedule, "talos")
    plan = parse_plan(converted)
    q = q[:, [joints.index(j) for j in plan.robot.leg_joints]]  # the robot's order, as the motions'
    for phase in plan.phases:
        k0 = int(round(phase.t0 / 0.03))
        t = np.arange(int(round((phase.t1 - phase.t0) / 0.03)) + 1) * 0.03
        assert np.allclose(phase.motion.evaluate(t), q[k0 : k0 + t.size], atol=1e-9)
    from safemotion.certify.walk import join_checks

    joins = join_checks(plan, 1e-6)
    assert len(joins) == 6 and all(c.ok for c in joins)
    from safemotion.interop.csv_angles import main as convert

    (tmp_path / "schedule.json").write_text(json.dumps(schedule))
    args = [str(path), str(1 / 0.03), str(tmp_path / "schedule.json"), "talos", str(tmp_path / "w.json")]
    assert convert(args) == 0 and len(assert_valid(tmp_path / "w.json", "plan")["phases"]) == 3
    with pytest.raises(InvalidInput, match="line 3"):
        bad = tmp_path / "bad.csv"
        bad.write_text(",".join(joints) + "\n" + ",".join(["0"] * 12) + "\n" + ",".join(["nan"] * 12))
        from_csv(bad, 100.0, schedule[:1], "talos")


def test_a_drake_bspline_trajectory_becomes_the_same_walk(document):
    """A cubic B-spline in Drake's layout (knots, order 4, control points as (joints, 1) columns) through
    Crocoddyl's knot angles, with its schedule: each phase equals the trajectory to 1e-9 rad (taken exactly,
    not refitted), the phases join C²; another order, a knot count that does not fit, NaN or a phase outside
    the trajectory are refused by name."""
    from safemotion.interop.drake import from_drake
    from safemotion.interop.splines import whole_spline

    raw = json.loads(RAW.read_text())
    joints, index = raw["joints"], raw["q_index"]
    q = np.asarray(raw["xs"])[:, [index[j] for j in joints]]
    spline = whole_spline(np.arange(len(q)) * 0.03, q)
    columns = [row.reshape(-1, 1) for row in spline.c]
    start = document["phases"][0]["t0"]
    schedule = [
        {"t0": p["t0"] - start, "t1": p["t1"] - start, "contacts": p["contacts"]} for p in document["phases"]
    ]
    plan = parse_plan(from_drake(spline.t, 4, columns, joints, schedule, "talos"))
    order = [joints.index(j) for j in plan.robot.leg_joints]
    for phase in plan.phases:
        t = np.linspace(0.0, phase.t1 - phase.t0, 50)
        assert np.allclose(phase.motion.evaluate(t), spline(phase.t0 + t)[:, order], atol=1e-9)
    from safemotion.certify.walk import join_checks

    assert all(c.ok for c in join_checks(plan, 1e-6))
    for args, match in (
        ((spline.t, 3, columns), "order 3"),
        ((spline.t[1:], 4, columns), "knots for"),
        ((spline.t, 4, [c * np.nan for c in columns]), "NaN"),
    ):
        with pytest.raises(InvalidInput, match=match):
            from_drake(*args, joints, schedule, "talos")
    with pytest.raises(InvalidInput, match="not inside"):
        from_drake(spline.t, 4, columns, joints, [{**schedule[0], "t1": 99.0}], "talos")


def test_the_fast_verdict_stops_at_the_first_violation(document, capsys):
    """Without --full, a failed contact check is the walk's verdict: no phase is certified, each is named
    unexamined; --json reports the same."""
    plan = parse_plan(document, CROCODDYL)
    fast = verify_plan(plan)
    assert fast.status == "violated" and fast.exit_code == 1
    assert fast.results == [] and fast.unexamined == (0, 1, 2)
    assert main(["verify", str(CROCODDYL), "--json"]) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["status"] == "violated" and report["unexamined_phases"] == [0, 1, 2]
    assert any(c["what"] == "touch-down" and not c["ok"] for c in report["checks"])


def test_a_join_that_jumps_and_a_stance_foot_that_moves_are_named(ours):
    """q of one joint jumps by 1 mrad at the start of phase 2; the stance sole of phases 0–1 moves 5 mm in
    the schedule: the checks say which, where and how much, and the walk is violated before any phase is
    certified."""
    d = copy.deepcopy(ours)
    joint = next(iter(d["phases"][2]["splines"]))
    d["phases"][2]["splines"][joint]["coefficients"][0] += 1e-3
    support = next(iter(d["phases"][0]["contacts"]))
    d["phases"][1]["contacts"][support]["x"] += 0.005
    checked = verify_plan(parse_plan(d))
    assert checked.status == "violated" and checked.results == []
    failed = {(c.what, c.text.split()[0]): c for c in checked.checks if not c.ok}
    jump = failed[("join", "q")]  # then q̇ and q̈ jump too: the spline's first coefficients moved
    assert jump.phase == 2 and jump.value == pytest.approx(1e-3, rel=1e-6) and joint in jump.text
    assert ("join", "q̇") in failed and ("join", "q̈") in failed
    assert failed[("stance", support)].phase == 1
    assert failed[("stance", support)].value == pytest.approx(0.005, rel=1e-6)
    assert f"{support} sole in contact in phases 0 and 1: moves 5 mm" in failed[("stance", support)].text


def test_crocoddyl_central_ends_continue_q_and_its_speed():
    """The other end condition: each phase's cubic takes the knots' central difference at its ends, so q
    and q̇ continue between phases (join 1) except where a phase starts at an impulse (Crocoddyl's touch-down,
    where its q̇ jumps: join 0), and pass through every knot."""
    raw = json.loads(RAW.read_text())
    doc = from_crocoddyl(raw, ends="central")
    assert [p.get("join") for p in doc["phases"]] == [None, 1, 0]  # phase 2 starts at the touch-down
    plan = parse_plan(doc, CROCODDYL)
    from safemotion.certify.walk import join_checks

    joins = join_checks(plan, 1e-9)
    assert len(joins) == 3 and all(c.ok for c in joins)
    q = np.asarray(raw["xs"])[:, [raw["q_index"][j] for j in plan.robot.leg_joints]]
    t = np.asarray(raw["t"])
    for phase in plan.phases:
        inside = (t >= phase.t0 - 1e-9) & (t <= phase.t1 + 1e-9)
        assert np.allclose(phase.motion.evaluate(t[inside] - phase.t0), q[inside], atol=1e-9)
    with pytest.raises(InvalidInput, match="not-a-knot, central"):
        from_crocoddyl(raw, ends="natural")


def test_our_continuous_gait_is_certified_whole():
    """Start, swing, transfer, mirrored swing, mirrored transfer, stop (examples/gait_hoap3: the motions hand
    over their speed): placed in the world from their chain targets, every phase certified against their
    own safety, q, q̇ and q̈ continuous at every join, each landing on its scheduled pose."""
    import safemotion as sm
    from safemotion.interop.ours import from_chain
    from safemotion.library.gait import gait_walk, load_gait

    robot = sm.load_robot("hoap3")
    chain = [m.to_dict() for m in gait_walk(robot, load_gait(robot, ROOT / "examples" / "gait_hoap3"), 1)]
    doc = from_chain(chain)
    plan = parse_plan(doc)
    assert [ph.kind for ph in plan.phases] == ["double", "single", "double", "single", "double", "double"]
    checked = verify_plan(plan, safety=Safety.from_dict(doc["safety"]))
    assert checked.status == "certified" and len(checked.results) == 6
    joins = [c for c in checked.checks if c.what == "join"]
    assert len(joins) == 15 and all(c.ok for c in joins)  # 5 joins × (q, q̇, q̈)
    assert sum(c.what == "touch-down" and c.ok for c in checked.checks) == 2
    assert max(abs(float(np.max(np.abs(ph.motion.evaluate([0.0], 1))))) for ph in plan.phases[1:]) > 0.01


def test_the_crocoddyl_converter_command_and_trimming(tmp_path, capsys):
    """`python -m safemotion.interop.crocoddyl RAW WALK [PHASES]` writes a valid document; `trimmed` cuts
    Crocoddyl's output to some of its phases (times kept)."""
    from safemotion.interop.crocoddyl import main as convert
    from safemotion.interop.crocoddyl import trimmed

    out = tmp_path / "walk.json"
    assert convert([str(RAW), str(out), "2"]) == 0 and "2 phases written" in capsys.readouterr().out
    doc = assert_valid(out, "plan")
    assert [len(p["contacts"]) for p in doc["phases"]] == [2, 1]
    single = trimmed(json.loads(RAW.read_text()), 1, 1)
    converted = from_crocoddyl(single)
    assert len(converted["phases"]) == 1 and list(converted["phases"][0]["contacts"]) == ["left"]
    assert converted["phases"][0]["t0"] == pytest.approx(3.0) and len(single["t"]) == 36
    assert convert([]) == 2
