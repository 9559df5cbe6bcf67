"""Double support: the split of the ground wrench between the feet (sums, combined CoP = ZMP, load ratio,
corner forces ≥ 0 exactly when each CoP is in its sole) and the torques against Pinocchio's RNEA with both
feet's wrenches as external forces (zero residual on the floating base)."""

import numpy as np
import pinocchio as pin
import pytest

from reference import floating_state
from safemotion.certify.constraints import sole_corners
from safemotion.model.double_support import build_double_support, evaluate_double_support, smooth_ramp


@pytest.fixture(scope="module", params=["right", "left"])
def model(hoap3, request):
    return build_double_support(hoap3, request.param)


def random_state(robot, rng):
    lo, hi = robot.limit_array("q_min"), robot.limit_array("q_max")
    q = lo + (hi - lo) * rng.uniform(0.3, 0.7, 12)
    return q, rng.normal(scale=1.0, size=12), rng.normal(scale=5.0, size=12)


def random_cases(model, robot, seed: int, n: int, loads=(0.0, 1.0)):
    """n random states and load fractions, with the model's quantities at each: (q, q̇, q̈, K, out)."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q, dq, ddq = random_state(robot, rng)
        k = rng.uniform(*loads)
        yield q, dq, ddq, k, evaluate_double_support(model, q, dq, ddq, k)


def test_split_sums_to_the_total_wrench_with_the_combined_cop_at_the_zmp(hoap3, model):
    for _, _, _, k, out in random_cases(model, hoap3, 0, 50):
        total, dep, arr = out["wrench_total"], out["wrench_departing"], out["wrench_arriving"]
        r = out["arriving_rotation"].reshape(3, 3)
        p = out["arriving_position"]
        f_arr = r @ arr[:3]
        m_arr = r @ arr[3:] + np.cross(p, f_arr)  # about the world origin
        scale = abs(total[2])
        assert np.allclose(dep[:3] + f_arr, total[:3], atol=1e-9 * scale)
        assert np.allclose(dep[3:] + m_arr, total[3:], atol=1e-9 * scale)
        assert np.isclose(f_arr[2], k * total[2]) and np.isclose(dep[2], (1 - k) * total[2])
        combined = (1 - k) * out["cop_departing"] + k * out["cop_arriving"]
        assert np.allclose(combined, out["zmp"], atol=1e-12)
        assert np.allclose(
            out["departing_from_rnea"], dep, atol=1e-9 * scale
        )  # the RNEA agrees with the split


def test_corner_forces_reproduce_each_foot_load_and_are_nonnegative_iff_its_cop_is_in_its_sole(hoap3, model):
    for _, _, _, k, out in random_cases(model, hoap3, 1, 200, (0.05, 0.95)):
        fz = out["wrench_total"][2]
        for foot, share in ((model.departing, 1 - k), (model.arriving, k)):
            corners = out[f"corners_{'departing' if foot == model.departing else 'arriving'}"]
            assert np.isclose(corners.sum(), share * fz)
            wrench = out["wrench_departing" if foot == model.departing else "wrench_arriving"]
            xy = np.array(list(sole_corners(hoap3, foot).values()))
            cop = np.array([-wrench[4], wrench[3]]) / wrench[2]  # in that foot's sole frame
            assert np.allclose(corners @ xy / corners.sum(), cop, atol=1e-9)
            (x0, x1), (y0, y1) = hoap3.soles[foot]["x"], hoap3.soles[foot]["y"]
            inside = x0 <= cop[0] <= x1 and y0 <= cop[1] <= y1
            if fz > 0:
                assert inside == bool(np.all(corners >= -1e-12))


def test_torques_equal_pinocchio_with_both_feet_wrenches(hoap3, model):
    for q, dq, ddq, _k, out in random_cases(model, hoap3, 2, 30):
        pm, data, qf, vf, af, fid, idx = floating_state(hoap3, model.departing, q, dq, ddq)
        fext = [pin.Force.Zero() for _ in range(pm.njoints)]
        for foot, key in ((model.departing, "wrench_departing"), (model.arriving, "wrench_arriving")):
            frame = pm.frames[pm.getFrameId(hoap3.sole_frame(foot))]
            w = out[key]
            fext[frame.parentJoint] += frame.placement.act(pin.Force(w[:3], w[3:]))
        tau_full = pin.rnea(pm, data, qf, vf, af, fext)
        scale = np.abs(tau_full).max()
        assert np.allclose(tau_full[:6], 0, atol=1e-9 * scale)  # both feet carry the whole robot
        tau = np.array([tau_full[idx[n][1]] for n in hoap3.leg_joints])
        assert np.allclose(out["tau"], tau, atol=1e-9 * scale)


def test_ramp_moves_the_load_at_rest():
    tau = np.linspace(0, 1, 101)
    k = smooth_ramp(tau)
    assert k[0] == 0 and k[-1] == 1 and np.all(np.diff(k) >= 0)
    assert np.isclose((smooth_ramp(1e-6) - smooth_ramp(0)) / 1e-6, 0, atol=1e-5)


def test_with_both_soles_flat_each_cop_lies_on_the_floor_under_its_foot(hoap3, model):
    q = np.zeros(12)  # the zero posture: both soles flat on the floor, side by side
    for k in (0.0, 0.3, 1.0):
        out = evaluate_double_support(model, q, q, q, k)
        r, p = out["arriving_rotation"].reshape(3, 3), out["arriving_position"]
        assert np.allclose(r, np.eye(3), atol=1e-12) and abs(p[2]) < 1e-12
        arr = out["wrench_arriving"]
        local = np.array([-arr[4], arr[3]]) / arr[2] if k > 0 else None
        if local is not None:
            assert np.allclose(r[:2, :2] @ local + p[:2], out["cop_arriving"], atol=1e-12)
    # standing still on both feet with the CoM between them: half the load each keeps both CoPs in their soles
    out = evaluate_double_support(model, q, q, q, 0.5)
    assert np.all(out["corners_departing"] > 0) and np.all(out["corners_arriving"] > 0)
    # all of it on one foot puts that foot's CoP under the CoM, outside its sole: a negative corner force
    assert np.any(evaluate_double_support(model, q, q, q, 0.0)["corners_departing"] < 0)
