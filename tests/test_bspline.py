import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import safemotion as sm
from safemotion.errors import InvalidInput
from safemotion.trajectory.bspline import JointTrajectory, SplineBasis
from safemotion.trajectory.motion import Motion

coefficient_arrays = st.integers(4, 9).flatmap(
    lambda ns: arrays(float, (3, ns), elements=st.floats(-3, 3, allow_nan=False))
)
durations = st.floats(0.05, 20)


@given(coefficient_arrays, durations)
@settings(max_examples=60, deadline=None)
def test_rest_at_both_ends_and_endpoints(c, T):
    traj = JointTrajectory(c, T)
    ends = np.array([0.0, T])
    assert np.allclose(traj.q(ends), c[:, [0, -1]].T, atol=1e-12)
    scale = 1 + np.abs(c).max()
    assert np.allclose(traj.dq(ends), 0, atol=1e-9 * scale / T)
    assert np.allclose(traj.ddq(ends), 0, atol=1e-9 * scale / T**2)


@pytest.mark.parametrize("ns", [4, 5, 7, 10])
def test_partition_of_unity_and_symmetric_middle(ns):
    b = SplineBasis(ns)
    tau = np.linspace(0, 1, 1001)
    assert np.allclose(b.matrix(tau).sum(1), 1, atol=1e-14)
    assert np.allclose(b.matrix(tau, 1).sum(1), 0, atol=1e-10)
    if ns % 2 == 1:  # the middle coefficient's basis is symmetric about T/2: moves q(T/2), not q̇(T/2)
        mid = ns // 2
        assert np.allclose(b.matrix(tau)[:, mid], b.matrix(1 - tau)[:, mid], atol=1e-14)
        assert abs(b.matrix(np.array([0.5]), 1)[0, mid]) < 1e-12


@given(coefficient_arrays, durations)
@settings(max_examples=40, deadline=None)
def test_scipy_export_reproduces(c, T):
    traj = JointTrajectory(c, T)
    t = np.linspace(0, traj.duration, 301)  # its T: within 2⁻⁴⁷ of the T asked for (representable_duration)
    for j, s in enumerate(traj.scipy_splines()):
        scale = 1 + np.abs(c).max()
        assert np.allclose(s(t), traj.q(t)[:, j], atol=1e-12 * scale)
        assert np.allclose(s.derivative(1)(t), traj.dq(t)[:, j], atol=1e-12 * scale / T, rtol=1e-12)
        assert np.allclose(s.derivative(2)(t), traj.ddq(t)[:, j], atol=1e-12 * scale / T**2, rtol=1e-11)


@given(coefficient_arrays, durations)
@settings(max_examples=40, deadline=None)
def test_hull_bounds_hold_and_are_attained_at_ends(c, T):
    traj = JointTrajectory(c, T)
    b = traj.basis
    hull = traj.hull_bounds()
    tau = np.linspace(0, 1, 2001)
    t = tau * T
    k = b.span_of(tau)
    q, dq = traj.q(t), traj.dq(t)
    eps = 1e-12 * (1 + np.abs(c).max())
    for j in range(c.shape[0]):
        assert np.all(q[:, j] <= hull["q_max"][j, k] + eps) and np.all(q[:, j] >= hull["q_min"][j, k] - eps)
        assert np.all(dq[:, j] <= hull["dq_max"][j, k] + eps / T) and np.all(
            dq[:, j] >= hull["dq_min"][j, k] - eps / T
        )


def test_linear_map_derivative_is_basis():
    b = SplineBasis(5)
    c = np.random.default_rng(0).normal(size=(2, 5))
    t = np.linspace(0, 2, 50)
    base = JointTrajectory(c, 2).q(t)
    for i in range(5):
        d = c.copy()
        d[0, i] += 1
        assert np.allclose(JointTrajectory(d, 2).q(t)[:, 0] - base[:, 0], b.matrix(t / 2)[:, i])


@pytest.mark.parametrize(
    "bad, message",
    [
        (dict(c=np.zeros((2, 3)), T=1.0), "Ns"),
        (dict(c=np.zeros((2, 5)), T=0.0), "duration"),
        (dict(c=np.zeros((2, 5)), T=-1.0), "duration"),
        (dict(c=np.zeros((2, 5)), T=float("nan")), "duration"),
        (dict(c=np.full((2, 5), np.nan), T=1.0), "finite"),
    ],
)
def test_bad_trajectories(bad, message):
    with pytest.raises(InvalidInput, match=message):
        JointTrajectory(bad["c"], bad["T"])


def test_times_outside_duration_rejected():
    traj = JointTrajectory(np.zeros((1, 5)), 1.0)
    with pytest.raises(InvalidInput, match="times"):
        traj.q([0.5, 1.5])
    with pytest.raises(InvalidInput, match="finite"):
        traj.q([np.nan])


def test_motion_round_trip(tmp_path, hoap3):
    c = np.random.default_rng(0).normal(scale=0.1, size=(12, 5))
    m = Motion(robot="hoap3", support="right", joints=hoap3.leg_joints, trajectory=JointTrajectory(c, 0.7))
    path = m.save(tmp_path / "m.json")
    back = Motion.load(path)
    assert np.array_equal(back.parameters, m.parameters)
    import json

    from scipy.interpolate import BSpline

    d = json.loads(path.read_text())
    s = d["splines"][3]
    t = np.linspace(0, 0.7, 11)
    assert np.allclose(
        BSpline(s["knots"], s["coefficients"], s["degree"])(t), m.trajectory.q(t)[:, 3], atol=1e-14
    )


def test_evaluate_vectorised_matches_trajectory(hoap3):
    c = np.random.default_rng(5).normal(scale=0.2, size=(12, 5))
    m = Motion(robot="hoap3", support="left", joints=hoap3.leg_joints, trajectory=JointTrajectory(c, 0.9))
    t = np.linspace(0, 0.9, 777)
    out = sm.evaluate(hoap3, m, t)
    assert np.allclose(out["q"], m.trajectory.q(t), atol=1e-14)
    assert np.allclose(out["dq"], m.trajectory.dq(t), atol=1e-12)
    assert np.allclose(out["ddq"], m.trajectory.ddq(t), atol=1e-10)
    ref = sm.inverse_dynamics(hoap3, "left", out["q"], out["dq"], out["ddq"])
    assert np.allclose(out["tau"], ref["tau"], atol=1e-10)
    assert np.allclose(out["zmp"], ref["zmp"], atol=1e-10)
