"""Motions that hand over their speed (issue 28 item 1): free spline ends, exact joins, bad chains refused.

A step planned as two motions under the full contact model — the lift (rest → moving, the swing sole at its
apex) and the landing (moving → rest), the landing handed the lift's last three control points and its knot
spacing — each certified, re-proven from its file, checked at 10⁴ instants against Pinocchio, and joined
with the same q, q̇ and q̈ read from the files alone."""

from __future__ import annotations

import dataclasses
import json
from fractions import Fraction

import casadi as ca
import numpy as np
import pytest

import safemotion as sm
from reference import pinocchio_dynamics
from safemotion.errors import InvalidInput
from safemotion.plan import methods
from safemotion.plan.problem import Problem
from safemotion.tasks.step import step_task
from safemotion.tasks.task import Condition
from safemotion.trajectory.bspline import JointTrajectory, SplineBasis, exact_span_polynomials
from safemotion.trajectory.chain import check_chain, end_state
from safemotion.trajectory.motion import Motion
from safemotion.trajectory.spline import SplineMotion

ENDS = [("rest", "rest"), ("rest", "free"), ("free", "rest"), ("free", "free")]


@pytest.mark.parametrize("ends", ENDS)
def test_every_basis_is_exact_and_rests_where_it_says(ends):
    basis = SplineBasis(8, ends)
    assert basis.n_control == basis.n_spans + 3 and basis.expansion.shape == (basis.n_control, 8)
    exact = np.array(exact_span_polynomials(8, ends), dtype=float)
    assert np.allclose(exact, basis.span_polynomials, rtol=0, atol=1e-12)
    rng = np.random.default_rng(3)
    traj = JointTrajectory(rng.normal(size=(3, 8)), 0.7, ends)
    t = np.linspace(0, traj.duration, 101)
    splines = traj.scipy_splines()
    for d in range(3):
        got = np.stack([s(t, nu=d) for s in splines], axis=1)
        assert np.allclose(got, traj.evaluate(t, d), rtol=1e-12, atol=1e-9)
    motion = Motion("hoap3", "right", ("a", "b", "c"), traj)
    for side, end in zip(("start", "end"), ends):
        speeds = [(dq, ddq) for _, dq, ddq in end_state(motion, side).values()]
        assert all(dq == ddq == 0 for dq, ddq in speeds) == (end == "rest")  # exactly, in rationals
    again = Motion.from_dict(json.loads(json.dumps(motion.to_dict())))
    assert again.trajectory.ends == ends and np.array_equal(again.parameters, motion.parameters)


def _handover(robot):
    """The thesis's step as a lift (τ 0 → ½ of the step) then a landing, 0.3 s each on 5 knot spans."""
    full = step_task(robot, n_coefficients=6)
    c = {x.name: x for x in full.conditions}
    n = len(robot.leg_joints)
    gentle = Condition(  # the lift hands over a speed the landing can take back (rad/s, rad/s²)
        "handover_speed",
        1.0,
        lambda v: ca.vertcat(v["dq"], v["ddq"]),
        (-0.5,) * n + (-5.0,) * n,
        (0.5,) * n + (5.0,) * n,
    )
    lift = dataclasses.replace(
        full,
        name="step_lift",
        ends=("rest", "free"),
        conditions=(
            c["start_pose"],
            dataclasses.replace(c["clearance_quarter"], tau=0.5),
            dataclasses.replace(c["clearance_mid"], tau=1.0),
            gentle,
        ),
        duration_bounds=(0.3, 0.3),
        initial_duration=0.3,
    )
    a = methods.exchange(Problem.build(robot, lift)).motion
    h = a.trajectory.knot_spacing
    land = dataclasses.replace(
        full,
        name="step_land",
        ends=("free", "rest"),
        start_points=tuple(map(tuple, a.trajectory.control_points[:, -3:])),
        conditions=(dataclasses.replace(c["clearance_three_quarters"], tau=0.5), c["end_pose"]),
        duration_bounds=(5 * h, 5 * h),
        initial_duration=5 * h,
        initial_posture=tuple(a.trajectory.q([a.duration])[0]),
    )
    return a, methods.exchange(Problem.build(robot, land)).motion


@pytest.fixture(scope="module")
def handover(hoap3, tmp_path_factory):
    folder = tmp_path_factory.mktemp("chain")
    lift, land = _handover(hoap3)
    return lift.save(folder / "lift.json"), land.save(folder / "land.json")


@pytest.mark.slow
def test_a_step_planned_as_two_motions_joins_exactly_and_each_is_certified(hoap3, handover):
    lift, land = (sm.Motion.load(p).for_robot(hoap3) for p in handover)
    assert lift.trajectory.ends == ("rest", "free") and land.trajectory.ends == ("free", "rest")
    assert lift.task["contact"] == land.task["contact"] == "cone"
    for motion in (lift, land):
        assert motion.certified and sm.certify(hoap3, motion).certified  # re-proven from the file
    check_chain([("lift", lift), ("land", land)])
    # from the files alone (their portable splines, floating point): the same state at the join
    portable = [SplineMotion.from_dict(json.loads(p.read_text())).for_robot(hoap3) for p in handover]
    for d in range(3):
        a, b = portable[0].evaluate([lift.duration], d)[0], portable[1].evaluate([0.0], d)[0]
        assert np.allclose(a, b, rtol=0, atol=1e-12), d
    assert np.abs(portable[0].evaluate([lift.duration], 1)).max() > 0.05  # it does hand over a speed
    # the files record the state each one leaves and expects
    records = [json.loads(p.read_text())["boundary"] for p in handover]
    assert records[0]["end"]["dq"] == records[1]["start"]["dq"]
    assert records[0]["end"]["knot_spacing_s"] == records[1]["start"]["knot_spacing_s"]


@pytest.mark.slow
def test_verify_takes_a_chain_and_refuses_one_that_does_not_join(handover, capsys):
    from safemotion.cli import main

    lift, land = (str(p) for p in handover)
    assert main(["verify", lift, land]) == 0
    out = capsys.readouterr().out
    assert "every join exact" in out and out.count("CERTIFIED") == 2
    assert main(["verify", land, lift]) == 3
    assert "lift.json does not start where land.json ends" in capsys.readouterr().err


@pytest.mark.slow
def test_the_two_motions_meet_their_limits_at_dense_instants(hoap3, handover):
    limits = {k: hoap3.limit_array(k) for k in ("q_min", "q_max", "dq_max", "tau_max")}
    for path in handover:
        motion = sm.Motion.load(path).for_robot(hoap3)
        t = np.linspace(0.0, motion.duration, 10_000)
        q, dq, ddq = (motion.trajectory.evaluate(t, d) for d in range(3))
        assert np.all(q >= limits["q_min"]) and np.all(q <= limits["q_max"])
        assert np.all(np.abs(dq) <= limits["dq_max"])
        for k in range(0, t.size, 10):  # 10³ instants through Pinocchio's RNEA
            tau, _ = pinocchio_dynamics(hoap3, motion.support, q[k], dq[k], ddq[k])
            assert np.all(np.abs(tau) <= limits["tau_max"])


@pytest.mark.slow
def test_the_chain_replays_in_physics_as_one_run(hoap3, handover):
    """Lift then landing back to back in MuJoCo (the planned torques fed forward, PD on the joints): no
    fall, the support sole slips ≤ 1 mm while loaded (world frame), the swing sole lands within 1 cm and 3°
    of its planned world pose, torque demand ≤ 1 × the limits."""
    from safemotion.model.evaluate import motion_values
    from safemotion.simulate.replay import Replay

    lift, land = (sm.Motion.load(p).for_robot(hoap3) for p in handover)
    t = np.linspace(0.0, lift.duration, 50)
    planned = motion_values(hoap3, lift, t)  # the model's evaluation follows the free end's basis
    assert np.allclose(planned["q"], lift.trajectory.q(t), rtol=0, atol=1e-12)
    assert np.allclose(planned["dq"], lift.trajectory.dq(t), rtol=0, atol=1e-9)
    sim = Replay(hoap3).run([lift, land])
    assert not sim.fell and sim.saturated_fraction == 0.0 and sim.torque_ratio_max <= 1.0
    assert sim.support_slip_loaded_max_mm <= 1.0 and sim.support_yaw_max_deg <= 0.5
    assert sim.landing_error_mm <= 10.0 and sim.landing_yaw_error_deg <= 3.0


def test_a_chain_that_does_not_join_is_refused_by_name():
    rng = np.random.default_rng(5)
    joints = ("a", "b")
    lift = Motion("hoap3", "right", joints, JointTrajectory(rng.normal(size=(2, 6)), 0.3, ("rest", "free")))
    h = lift.trajectory.knot_spacing
    points = rng.normal(size=(2, 6))
    points[:, :3] = lift.trajectory.control_points[:, -3:]
    land = Motion("hoap3", "left", joints, JointTrajectory(points, 5 * h, ("free", "rest")))
    check_chain([("lift", lift), ("land", land)])  # the same three control points, the same h: exact
    assert end_state(lift, "end") == end_state(land, "start")
    off = points.copy()
    off[1, 2] = np.nextafter(off[1, 2], np.inf)  # one ulp
    bad = Motion("hoap3", "left", joints, JointTrajectory(off, 5 * h, ("free", "rest")))
    with pytest.raises(InvalidInput, match=r"land does not start where lift ends: q of 'b'"):
        check_chain([("lift", lift), ("land", bad)])
    slower = Motion("hoap3", "left", joints, JointTrajectory(points, 6 * h, ("free", "rest")))
    with pytest.raises(InvalidInput, match=r"dq of 'a' jumps"):  # another knot spacing: another speed
        check_chain([("lift", lift), ("slower", slower)])
    at_rest = Motion("hoap3", "left", joints, JointTrajectory(rng.normal(size=(2, 5)), 0.4))
    with pytest.raises(InvalidInput, match="rest does not start where lift ends"):
        check_chain([("lift", lift), ("rest", at_rest)])
    assert all(v[1] == Fraction(0) for v in end_state(at_rest, "start").values())


def test_an_edited_boundary_record_is_refused():
    rng = np.random.default_rng(6)
    motion = Motion(
        "hoap3", "right", ("a", "b"), JointTrajectory(rng.normal(size=(2, 6)), 0.3, ("rest", "free"))
    )
    d = json.loads(json.dumps(motion.to_dict()))
    d["boundary"]["end"]["dq"]["a"] += 0.1
    with pytest.raises(InvalidInput, match="'boundary' states are not those of its parametrisation"):
        Motion.from_dict(d)
    d = json.loads(json.dumps(motion.to_dict()))
    d["parametrisation"]["ends"] = ["rest", "sliding"]
    with pytest.raises(InvalidInput, match="ends must be two of"):
        Motion.from_dict(d)
