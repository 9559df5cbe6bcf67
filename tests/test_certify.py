"""Certificates of HOAP-3 motions against dense sampling; the verify command."""

import json

import casadi as ca
import numpy as np
import pytest

import safemotion as sm
from safemotion.certify.certificate import Certificate, Certifier
from safemotion.certify.constraints import constraint_expressions
from safemotion.cli import main
from safemotion.trajectory.bspline import JointTrajectory, SplineBasis
from safemotion.trajectory.motion import rest_motion

LEAN = 0.2  # rad of hip and ankle roll: the CoM over the right sole


def standing(n=12):
    """Knees slightly bent, CoM over the right sole, left foot a little apart from the right."""
    q = np.zeros(n)
    q[[1, 7]], q[[5, 11]] = LEAN, -LEAN
    q[7], q[11] = LEAN + 0.05, -LEAN - 0.05
    q[[2, 8]], q[[3, 9]], q[[4, 10]] = -0.15, 0.3, -0.15
    return q


def random_motion(robot, seed, scale=0.05, duration=1.0):
    rng = np.random.default_rng(seed)
    base = standing()
    c = base[:, None] + rng.normal(scale=scale, size=(12, 5))
    c[:, 0] = c[:, -1] = base
    return sm.Motion(
        robot="hoap3", support="right", joints=robot.leg_joints, trajectory=JointTrajectory(c, duration)
    )


@pytest.fixture(scope="module")
def certifier(hoap3):
    return Certifier.build(hoap3, "right", 5)


@pytest.fixture(scope="module")
def dense_constraints(certifier):
    x, t = ca.SX.sym("x", 61), ca.SX.sym("t")
    g, _ = constraint_expressions(
        certifier.model, certifier.model.trajectory_expressions(SplineBasis(5), x, t)
    )
    return ca.Function("g", [x, t], [g])


@pytest.mark.parametrize("seed", range(6))
def test_bounds_hold_and_are_tight_against_dense_samples(certifier, dense_constraints, hoap3, seed):
    motion = random_motion(hoap3, seed, duration=[0.6, 1.0, 1.5][seed % 3])
    cert = certifier.certify(motion)
    T = motion.duration
    t = np.linspace(0, T, 100_001)
    dense = np.array(dense_constraints(motion.parameters, t[None, :]))
    K = cert.upper.shape[1]
    for j in range(K):
        sel = (t >= cert.cover[j] - 1e-15) & (t <= cert.cover[j + 1] + 1e-15)
        dmax = dense[:, sel].max(axis=1)
        assert np.all(cert.upper[:, j] >= dmax), "an upper bound is below a sampled value"
        excess = (cert.upper[:, j] - dmax) / cert.scales
        assert np.all(excess <= 0.01), f"tightness {excess.max():.4f} of range at interval {j}"
        # the lower bound is a point value (or a one-sided limit at a knot, where q̈ and so Γ jump),
        # close to the sampled maximum and below the upper bound
        assert np.all(cert.lower[:, j] >= dmax - 0.01 * cert.scales)
        assert np.all(cert.lower[:, j] <= cert.upper[:, j])
    assert cert.certified == bool(np.all(cert.upper <= 0))


def test_a_certificate_started_from_a_nearby_motions_cover_holds_against_dense_samples(
    certifier, dense_constraints, hoap3
):
    """`cover=`: the branch and bound starts from another certificate's final boxes (what the guaranteed
    planner does between iterates): its bounds still hold at 10⁵ instants, to the same tightness."""
    first = random_motion(hoap3, 3, duration=1.0)
    cover = certifier.certify(first).partition
    assert cover[0].size > 0 and np.all(cover[0] < cover[1])
    nearby = random_motion(hoap3, 4, duration=1.0)
    cert = certifier.certify(nearby, cover=cover)
    t = np.linspace(0, nearby.duration, 100_001)
    dense = np.array(dense_constraints(nearby.parameters, t[None, :]))
    for j in range(cert.upper.shape[1]):
        sel = (t >= cert.cover[j] - 1e-15) & (t <= cert.cover[j + 1] + 1e-15)
        dmax = dense[:, sel].max(axis=1)
        assert np.all(cert.upper[:, j] >= dmax)
        assert np.all((cert.upper[:, j] - dmax) / cert.scales <= 0.01)


def test_standing_still_is_certified_and_file_round_trip(hoap3, certifier, tmp_path):
    motion = rest_motion(hoap3, "right", 1.0, posture=standing())
    cert = certifier.certify(motion)
    assert cert.status == "certified", cert.violations()
    again = Certificate.from_dict(json.loads(json.dumps(cert.to_dict())))
    assert np.array_equal(again.upper, cert.upper) and again.certified
    path = motion.with_(certified=True, certificate=cert.to_dict()).save(tmp_path / "still.json")
    assert main(["verify", str(path)]) == 0


def test_fast_swing_violation_is_proven(hoap3, tmp_path, capsys):
    c = np.repeat(standing()[:, None], 5, axis=1)
    c[9, 2] = 1.2  # left knee flexes 1.2 rad and back in 0.2 s
    motion = sm.Motion(
        robot="hoap3", support="right", joints=hoap3.leg_joints, trajectory=JointTrajectory(c, 0.2)
    )
    path = motion.save(tmp_path / "fast.json")
    assert main(["verify", str(path), "--write"]) == 1
    out = capsys.readouterr().out
    assert "VIOLATED" in out and "dq_max[l_knee]" in out
    written = sm.Motion.load(path)
    assert written.certified is False and written.certificate["status"] == "violated"


def test_fast_verdict_of_a_violated_motion_agrees_with_the_full_certificate(hoap3, workspace):
    """verdict=True stops refining at the first proven violation: same verdict, a rigorous point value over
    the limit, every bound still above every proven point value, a fraction of the work."""
    c = np.repeat(standing()[:, None], 5, axis=1)
    c[9, 2] = 1.2
    motion = sm.Motion(
        robot="hoap3", support="right", joints=hoap3.leg_joints, trajectory=JointTrajectory(c, 0.2)
    )
    fast = sm.certify(hoap3, motion, verdict=True, workspace=workspace)
    full = sm.certify(hoap3, motion, workspace=workspace)
    assert fast.status == full.status == "violated"
    assert np.all(fast.upper >= full.lower - 1e-12) and np.all(full.upper >= fast.lower - 1e-12)
    assert fast.stats["rounds"] == 1 and fast.stats["boxes"] < full.stats["boxes"]


def test_verify_rejects_bad_file(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "something else"}')
    assert main(["verify", str(bad)]) == 3
    assert "expected a safemotion.motion/1 file, got format 'something else'" in capsys.readouterr().err


def test_certify_subset_of_constraints_and_bad_kind(hoap3):
    from safemotion.certify.certificate import certify
    from safemotion.errors import InvalidInput

    motion = rest_motion(hoap3, "right", 1.0, posture=standing())
    cert = certify(hoap3, motion, constraints=("tau", "zmp"), intervals=4)
    assert len(cert.constraints) == 28 and cert.upper.shape == (28, 4) and cert.certified
    with pytest.raises(InvalidInput, match="torque"):
        certify(hoap3, motion, constraints=("torque",))


def test_box_certificate_bounds_every_motion_in_the_box(hoap3, certifier, dense_constraints):
    motion = random_motion(hoap3, 11, scale=0.03)
    x = motion.parameters
    point = certifier.certify(motion)
    same = certifier.certify_box(x, x)
    assert np.array_equal(same.upper, point.upper)
    idx = np.array([j * 5 + 2 for j in (2, 3, 4, 8, 9, 10)])  # middle coefficient, sagittal joints
    lo, hi = x.copy(), x.copy()
    lo[idx] -= 0.02
    hi[idx] += 0.02
    box = certifier.certify_box(lo, hi, max_rounds=6)
    assert np.all(box.upper.max(axis=1) >= point.lower.max(axis=1))  # the centre is in the box
    rng = np.random.default_rng(0)
    t = np.linspace(0, motion.duration, 2001)
    for _ in range(100):
        xs = x.copy()
        xs[idx] = rng.uniform(lo[idx], hi[idx])
        dense = np.array(dense_constraints(xs, t[None, :]))
        assert np.all(box.upper.max(axis=1) >= dense.max(axis=1)), "a motion in the box exceeds the box bound"
    with pytest.raises(sm.SafeMotionError, match="box"):
        certifier.certify_box(hi, lo)


def test_joints_are_read_by_name_not_position(certifier, hoap3, tmp_path, capsys):
    """A file's `joints` decide which trajectory drives which joint: any order of joints with their
    splines gives the same certificate; names swapped without their data describe another motion."""
    motion = random_motion(hoap3, 11, scale=0.03)
    base = certifier.certify(motion)
    rng = np.random.default_rng(0)
    names, coeffs = list(motion.joints), motion.trajectory.coefficients
    order = rng.permutation(12)
    shuffled = motion.with_(
        joints=tuple(names[i] for i in order), trajectory=JointTrajectory(coeffs[order], motion.duration)
    )
    assert np.array_equal(certifier.certify(shuffled).upper, base.upper)
    i, j = names.index("r_knee"), names.index("l_knee")
    swapped_names = list(names)
    swapped_names[i], swapped_names[j] = names[j], names[i]
    renamed = motion.with_(joints=tuple(swapped_names))  # the right knee's data now drives the left knee
    swapped_data = coeffs.copy()
    swapped_data[[i, j]] = coeffs[[j, i]]
    described = motion.with_(trajectory=JointTrajectory(swapped_data, motion.duration))
    assert np.array_equal(certifier.certify(renamed).upper, certifier.certify(described).upper)
    assert not np.array_equal(certifier.certify(renamed).upper, base.upper)
    # the same through files and the CLI
    path = tmp_path / "shuffled.json"
    shuffled.save(path)
    data = json.loads(path.read_text())
    assert sm.Motion.load(path).joints == tuple(names[i] for i in order)
    code_shuffled = main(["verify", str(path)])
    motion.save(tmp_path / "base.json")
    assert code_shuffled == main(["verify", str(tmp_path / "base.json")])
    for bad, message in (("r_hip_yawz", "not a leg joint"), (None, "no trajectory")):
        broken = dict(data, joints=list(data["joints"]))
        if bad:
            broken["joints"][0] = bad
        else:
            broken["joints"][0] = broken["joints"][1]
        (tmp_path / "bad.json").write_text(json.dumps(broken))
        capsys.readouterr()
        assert main(["verify", str(tmp_path / "bad.json")]) == 3
        err = capsys.readouterr().err
        assert "error:" in err and ("more than once" in err or message in err)
