"""The symbolic model against Pinocchio's own algorithms on the URDF-rooted floating-base model."""

import numpy as np
import pinocchio as pin
import pytest

import safemotion as sm
from reference import centroidal_wrench, floating_state, pinocchio_dynamics, pinocchio_rnea_with_contact
from safemotion.model.evaluate import Evaluator

N_SAMPLES = 100


def random_states(robot, rng, n):
    lo, hi = robot.limit_array("q_min"), robot.limit_array("q_max")
    q = rng.uniform(lo, hi, (n, 12))
    dq = rng.uniform(-3, 3, (n, 12))
    ddq = rng.uniform(-30, 30, (n, 12))
    return q, dq, ddq


def rel_err(a, b):
    return np.abs(a - b).max() / max(1.0, np.abs(b).max())


@pytest.mark.parametrize("support", ["right", "left"])
def test_torques_and_wrench_match_pinocchio(robot, support):
    rng = np.random.default_rng(1)
    q, dq, ddq = random_states(robot, rng, N_SAMPLES)
    out = sm.inverse_dynamics(robot, support, q, dq, ddq)
    assert out["tau"].shape == (N_SAMPLES, 12) and out["wrench"].shape == (N_SAMPLES, 6)
    for i in range(N_SAMPLES):
        tau_ref, wrench_ref = pinocchio_dynamics(robot, support, q[i], dq[i], ddq[i])
        assert rel_err(out["tau"][i], tau_ref) < 1e-9
        assert rel_err(out["wrench"][i], wrench_ref) < 1e-9
        # Our wrench as an external force: the floating base needs no actuation, the legs our torques.
        base, tau_legs = pinocchio_rnea_with_contact(robot, support, q[i], dq[i], ddq[i], out["wrench"][i])
        assert np.abs(base).max() < 1e-9 * max(1.0, np.abs(wrench_ref).max())
        assert rel_err(out["tau"][i], tau_legs) < 1e-9
        wrench_c, _ = centroidal_wrench(robot, support, q[i], dq[i], ddq[i])
        assert rel_err(out["wrench"][i], wrench_c) < 1e-9


@pytest.mark.parametrize("support", ["right", "left"])
def test_kinematics_match_pinocchio(robot, support):
    rng = np.random.default_rng(2)
    swing = "left" if support == "right" else "right"
    ev = Evaluator.build(robot, support, native=False)
    q, dq, ddq = random_states(robot, rng, 20)
    out = ev.pointwise(q, dq, ddq)
    for i in range(20):
        model, data, qf, vf, af, fid, _ = floating_state(robot, support, q[i], dq[i], ddq[i])
        pin.forwardKinematics(model, data, qf, vf)
        pin.updateFramePlacements(model, data)
        sid = model.getFrameId(robot.sole_frame(swing))
        placement = data.oMf[sid]
        vel = pin.getFrameVelocity(model, data, sid, pin.LOCAL_WORLD_ALIGNED)
        assert np.allclose(out["swing_position"][i], placement.translation, atol=1e-12)
        assert np.allclose(out["swing_rotation"][i].reshape(3, 3), placement.rotation, atol=1e-12)
        assert np.allclose(out["swing_velocity"][i], vel.linear, atol=1e-10)
        assert np.allclose(out["swing_angular_velocity"][i], vel.angular, atol=1e-10)
        assert np.allclose(out["com"][i], pin.centerOfMass(model, data, qf), atol=1e-12)
        tau = out["tau"][i]
        assert np.isclose(out["power"][i, 0], np.sum(robot.motor_coefficient * tau**2 + tau * dq[i]))


def test_static_posture_zmp_is_com_projection(robot):
    rng = np.random.default_rng(3)
    for support in ("right", "left"):
        ev = Evaluator.build(robot, support, native=False)
        q = rng.uniform(robot.limit_array("q_min"), robot.limit_array("q_max"), (30, 12)) * 0.3
        z = np.zeros_like(q)
        out = ev.pointwise(q, z, z)
        weight = robot.mass * 9.81
        assert np.allclose(out["fz"][:, 0], weight, rtol=1e-12)
        assert np.allclose(out["zmp"], out["com"][:, :2], atol=1e-12)
        assert np.allclose(out["wrench"][:, :2], 0, atol=1e-9)
        assert np.allclose(out["friction"][:, 0], -((robot.mu * weight) ** 2))


def test_rerooted_mass_and_com_equal_urdf(robot):
    model = robot.pin_model
    data = model.createData()
    urdf_mass = sum(i.mass for i in pin.buildModelFromUrdf(robot.urdf_path).inertias)
    assert robot.mass == pytest.approx(urdf_mass, rel=1e-12)
    for support in ("right", "left"):
        tree = sm.model.quantities.support_tree(robot, support)
        assert tree.root_mass + sum(b.mass for b in tree.bodies) == pytest.approx(urdf_mass, rel=1e-12)
        # CoM at the neutral leg posture, in the URDF root frame vs ours (sole frame)
        qf = pin.neutral(model)
        pin.framesForwardKinematics(model, data, qf)
        com_root = pin.centerOfMass(model, data, qf)
        sole = data.oMf[model.getFrameId(robot.sole_frame(support))]
        z = np.zeros((1, 12))
        ours = Evaluator.build(robot, support, native=False).pointwise(z, z, z)["com"][0]
        assert np.allclose(ours, sole.actInv(com_root), atol=1e-12)


def test_hoap3_mass_and_limits(hoap3):
    assert hoap3.mass == pytest.approx(8.80, abs=0.01)
    assert len(hoap3.leg_joints) == 12
    assert hoap3.limits["r_knee"]["q_max"] == pytest.approx(np.radians(130))
    assert hoap3.soles["right"]["x"] == (-0.040, 0.068)


def test_collision_distance_feet_side_by_side(hoap3):
    z = np.zeros((1, 12))
    out = Evaluator.build(hoap3, "right", native=False).pointwise(z, z, z)
    # Feet 78 mm apart (ankle to ankle), inner edges 15 mm apart; cylinders through the inner corners.
    offset = np.sqrt(0.2**2 - 0.054**2)
    expected = 0.078 - 2 * 0.0315 + 2 * offset - 0.4
    assert out["collision_distance"][0, 0] == pytest.approx(expected, abs=1e-12)
    assert out["swing_position"][0] == pytest.approx([0, 0.078, 0], abs=1e-12)


def test_native_and_vm_agree(hoap3):
    rng = np.random.default_rng(4)
    q, dq, ddq = random_states(hoap3, rng, 50)
    a = Evaluator.build(hoap3, "right", native=True).pointwise(q, dq, ddq)
    b = Evaluator.build(hoap3, "right", native=False).pointwise(q, dq, ddq)
    for k in a:
        assert np.allclose(a[k], b[k], rtol=1e-12, atol=1e-12)


def test_electric_energy_matches_dense_quadrature(hoap3):
    c = np.random.default_rng(7).normal(scale=0.1, size=(12, 5))
    motion = sm.Motion(
        robot="hoap3", support="right", joints=hoap3.leg_joints, trajectory=sm.JointTrajectory(c, 0.8)
    )
    t = np.linspace(0, 0.8, 200_001)
    power = sm.evaluate(hoap3, motion, t)["power"][:, 0]
    dense = float(np.sum((power[1:] + power[:-1]) / 2 * np.diff(t)))
    assert sm.electric_energy(hoap3, motion) == pytest.approx(dense, rel=1e-6)
    still = sm.trajectory.motion.rest_motion(hoap3, "right", 2.0)
    tau = sm.inverse_dynamics(hoap3, "right", np.zeros(12), np.zeros(12), np.zeros(12))["tau"]
    assert sm.electric_energy(hoap3, still) == pytest.approx(2.0 * 0.1 * np.sum(tau**2), rel=1e-12)
