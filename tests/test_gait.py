"""The continuous gait (issue 28): HOAP-3's shipped gait (examples/gait_hoap3, `python tools/build_gait.py`)
re-proven from its files — every motion certified, every join of a walk exact — checked at 10⁴ instants,
and walked in MuJoCo as one run from standing still to standing still; the mirror map against Pinocchio."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import safemotion as sm
from reference import pinocchio_dynamics
from safemotion.errors import InvalidInput
from safemotion.library.gait import PARTS, gait_walk, load_gait
from safemotion.robot.mirror import REFLECT, _soles, mirror
from safemotion.trajectory.chain import check_chain
from safemotion.trajectory.spline import SplineMotion

FOLDER = Path(__file__).resolve().parent.parent / "examples" / "gait_hoap3"


@pytest.fixture(scope="module")
def gait(hoap3):
    return load_gait(hoap3, FOLDER)


@pytest.mark.parametrize("name", ["hoap3", "g1", "talos"])
def test_the_mirror_map_mirrors_both_soles(name):
    robot = sm.load_robot(name)
    flip = mirror(robot)
    q = np.random.default_rng(1).uniform(-0.4, 0.4, len(robot.leg_joints))
    assert np.array_equal(flip(flip(q)), q)
    a, b = _soles(robot, q), _soles(robot, flip(q))
    for x, y in (("right", "left"), ("left", "right")):
        assert np.allclose(REFLECT @ a[x].translation, b[y].translation, atol=1e-9)
        assert np.allclose(REFLECT @ a[x].rotation @ REFLECT, b[y].rotation, atol=1e-9)


def test_a_joint_without_its_twin_has_no_mirror(hoap3):
    import dataclasses

    lopsided = dataclasses.replace(hoap3, leg_joints=hoap3.leg_joints[:-1])  # l_ankle_roll left out
    with pytest.raises(InvalidInput, match="'r_ankle_roll' has no twin on the other leg"):
        mirror(lopsided)


@pytest.mark.slow
def test_the_shipped_gait_is_certified_from_its_files_and_joins_exactly(hoap3, gait):
    walk = gait_walk(hoap3, gait, 2, named=True)
    check_chain(walk)  # exact rationals
    for name, motion in walk[:6]:  # each distinct motion (the rest repeat): certified, re-proven here
        assert sm.certify(hoap3, motion).certified, name
        assert motion.task["contact"] == "cone" or motion.task["phase"] == "double"
    for name in PARTS:
        assert json.loads((FOLDER / f"{name}.json").read_text())["certified"] is True
    # from the files' portable splines (the mirrored ones from their own), floating point: one state
    splines = [SplineMotion.from_dict(m.to_dict()).for_robot(hoap3) for _, m in walk]
    for (na, a), (nb, _), sa, sb in zip(walk, walk[1:], splines, splines[1:]):
        for d in range(3):
            left, right = sa.evaluate([a.duration], d)[0], sb.evaluate([0.0], d)[0]
            assert np.allclose(left, right, rtol=0, atol=1e-12), (na, nb, d)
    speeds = [np.abs(m.trajectory.dq([0.0])).max() for _, m in walk[1:-1]]
    assert min(speeds) > 0.01  # the robot never stops between the start and the stop


def _rnea_both_feet(robot, departing: str, values: dict, k: int, q, dq, ddq):
    """(floating-base residual, leg torques) of Pinocchio's RNEA at a transfer's sample k, both soles'
    wrenches (the model's split, each in its sole frame) applied as external forces."""
    import pinocchio as pin

    from reference import floating_state

    arriving = "left" if departing == "right" else "right"
    pm, data, qf, vf, af, _, idx = floating_state(robot, departing, q, dq, ddq)
    fext = [pin.Force.Zero() for _ in range(pm.njoints)]
    for foot, key in ((departing, "wrench_departing"), (arriving, "wrench_arriving")):
        frame = pm.frames[pm.getFrameId(robot.sole_frame(foot))]
        w = values[key][k]
        fext[frame.parentJoint] += frame.placement.act(pin.Force(w[:3], w[3:]))
    tau_full = pin.rnea(pm, data, qf, vf, af, fext)
    return tau_full[:6], np.array([tau_full[idx[n][1]] for n in robot.leg_joints])


@pytest.mark.slow
def test_every_gait_motion_meets_its_limits_at_dense_instants(hoap3, gait):
    """q and q̇ at 10⁴ instants of every motion; torques at 10³ instants by Pinocchio's RNEA (a transfer's
    with both feet's wrenches as its closed-chain split gives them, which must leave the floating base in
    balance)."""
    from safemotion.model.evaluate import motion_values

    limits = {k: hoap3.limit_array(k) for k in ("q_min", "q_max", "dq_max", "tau_max")}
    for name, motion in gait_walk(hoap3, gait, 1, named=True)[:6]:
        t = np.linspace(0.0, motion.duration, 10_000)
        q, dq, ddq = (motion.trajectory.evaluate(t, d) for d in range(3))
        assert np.all(q >= limits["q_min"]) and np.all(q <= limits["q_max"]), name
        assert np.all(np.abs(dq) <= limits["dq_max"]), name
        if motion.task.get("phase") == "double":
            v = motion_values(hoap3, motion, t[::10])
            for k in range(v["tau"].shape[0]):  # Pinocchio's RNEA with both feet's wrenches (the split's)
                base, tau = _rnea_both_feet(hoap3, motion.support, v, k, q[10 * k], dq[10 * k], ddq[10 * k])
                assert np.abs(base).max() <= 1e-9 * max(1.0, np.abs(tau).max()), name  # the feet carry all
                assert np.allclose(tau, v["tau"][k], atol=1e-9 * max(1.0, np.abs(tau).max())), name
                assert np.all(np.abs(tau) <= limits["tau_max"]), name
        else:
            for k in range(0, t.size, 10):
                tau, _ = pinocchio_dynamics(hoap3, motion.support, q[k], dq[k], ddq[k])
                assert np.all(np.abs(tau) <= limits["tau_max"]), name


@pytest.mark.slow
def test_the_gait_walks_in_physics_without_stopping(hoap3, gait):
    """Standing still → 6 steps without stopping → standing still, as one MuJoCo run: no fall, every sole's
    slip ≤ 1 mm while loaded and its yaw ≤ 0.5° (world frame), every landing within 1 cm and 3° of its planned
    world pose, torque demand ≤ 1 × the limits, no saturation."""
    from safemotion.simulate.replay import Replay

    sim = Replay(hoap3).run(gait_walk(hoap3, gait, 3), hold_s=1.0)
    assert not sim.fell and sim.saturated_fraction == 0.0 and sim.torque_ratio_max <= 1.0
    assert sim.loaded_slip_max_mm <= 1.0 and sim.loaded_yaw_max_deg <= 0.5
    assert len(sim.landings) == 6
    assert all(x["error_mm"] <= 10.0 and x["yaw_error_deg"] <= 3.0 for x in sim.landings)


def test_a_transfer_s_energy_is_that_of_its_double_support(hoap3, gait):
    """`electric_energy` of a transfer integrates its closed-chain torques (it used the single-support
    model: a silently wrong number), checked against the trapezoid rule on 2·10⁴ instants."""
    from safemotion.model.evaluate import electric_energy, motion_values

    for name in ("swing", "transfer"):
        motion = gait[name]
        t = np.linspace(0.0, motion.duration, 20_001)
        v = motion_values(hoap3, motion, t)
        power = (hoap3.motor_coefficient * v["tau"] ** 2 + v["tau"] * v["dq"]).sum(axis=1)
        assert electric_energy(hoap3, motion) == pytest.approx(float(np.trapezoid(power, t)), rel=1e-4), name


def test_the_gait_command_walks_reports_and_compares_with_stop_and_go(tmp_path, capsys):
    """`safemotion gait`: the chain checked, its figures consistent, the walk document valid (the walk
    verifier certifies that document: tests/test_walk_verify.py), the report written; a folder that is not a
    gait refused (exit 3)."""
    from safemotion.cli import main
    from test_documents import assert_valid

    out = tmp_path / "gait"
    assert main(["gait", str(FOLDER), "--cycles", "1", "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "every join exact" in printed and "stop-and-go" in printed
    figures = json.loads((out / "gait.json").read_text())
    for f in (figures["gait"], figures["stop_and_go"]):
        assert f["distance_m"] > 0.05 and f["energy_j"] > 0
        assert f["speed_m_s"] == pytest.approx(f["distance_m"] / f["duration_s"])
    assert figures["gait"]["steps"] == 2
    plan = assert_valid(out / "walk_plan.json", "plan")
    assert [len(p["contacts"]) for p in plan["phases"]] == [2, 1, 2, 1, 2, 2]  # start, 2 steps, stop
    assert "stop-and-go" in (out / "report.html").read_text()
    assert main(["gait", str(tmp_path), "-o", str(tmp_path / "x")]) == 3
    assert not (tmp_path / "x").exists()
