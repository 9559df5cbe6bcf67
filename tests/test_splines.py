"""Certify any motion: per-joint B-splines of any degree on any knots, from the portable `splines` field
alone; sound against 10⁵ dense samples, same verdict as the planner's own format, under knot insertion and
joint reordering; URDF robots from a description; bad files refused clearly."""

import json

import casadi as ca
import numpy as np
import pytest
from scipy.interpolate import insert, make_interp_spline

import safemotion as sm
from reference import TALOS_LEGS, TALOS_SOLES, talos_urdf
from safemotion.certify.certificate import Certifier, SplineCertifier
from safemotion.certify.constraints import KINDS, constraint_expressions
from safemotion.cli import main
from safemotion.errors import InvalidInput
from safemotion.trajectory.spline import SplineMotion
from test_certify import random_motion, standing


def as_file(motion: sm.Motion) -> dict:
    """The portable part of a motion file only (no parametrisation, no task)."""
    d = motion.to_dict()
    return {k: d[k] for k in ("robot", "support", "joints", "splines", "duration")}


@pytest.fixture(scope="module")
def certifiers(hoap3):
    return Certifier.build(hoap3, "right", 5), {d: SplineCertifier.build(hoap3, "right", d) for d in (3, 5)}


@pytest.fixture(scope="module")
def dense_rows(hoap3):
    model = sm.Evaluator.build(hoap3, "right").model
    values = model.values(window=model.window_of(0))
    g, _ = constraint_expressions(model, values, KINDS)
    return ca.Function("g", [model.q, model.dq, model.ddq], [g])


def dense_max(dense_rows, motion: SplineMotion, cover, n=100_000):
    t = np.linspace(0, motion.duration, n)
    g = np.array(dense_rows(*(motion.evaluate(t, d).T for d in range(3))))
    return np.stack([g[:, (t >= cover[j]) & (t <= cover[j + 1])].max(1) for j in range(len(cover) - 1)], 1)


def other_planner(seed: int, degree: int, n_knots: int, rest: bool, duration: float = 1.2) -> dict:
    """A motion as another planner might write it: interpolating splines through random waypoints near a
    standing posture, non-uniform knots (scipy make_interp_spline), optionally not at rest at the ends."""
    rng = np.random.default_rng(seed)
    t = (
        np.linspace(0, duration, n_knots)
        + np.r_[0, rng.uniform(-0.3, 0.3, n_knots - 2), 0] * duration / n_knots
    )
    q = standing()[None, :] + rng.normal(scale=0.02, size=(n_knots, 12))
    if rest:
        q[-1] = q[0]
    rest_bc = [(d, np.zeros(12)) for d in range(1, (degree - 1) // 2 + 1)]  # q̇ (and q̈) = 0 at both ends
    bc = (rest_bc, rest_bc) if rest else None
    spline = make_interp_spline(t, q, k=degree, bc_type=bc)
    joints = list(sm.load_robot("hoap3").leg_joints)
    return {
        "robot": "hoap3",
        "support": "right",
        "joints": joints,
        "splines": [
            {"knots": spline.t.tolist(), "coefficients": spline.c[:, j].tolist(), "degree": degree}
            for j in range(12)
        ],
    }


@pytest.mark.parametrize("seed", range(3))
def test_own_family_from_splines_alone_gets_the_same_verdict(hoap3, certifiers, seed):
    family, general = certifiers
    motion = random_motion(hoap3, seed, scale=0.01 + 0.02 * seed)
    own = family.certify(motion)
    listed = general[3].certify(SplineMotion.from_dict(as_file(motion)))
    d = as_file(motion)
    keyed = general[3].certify(SplineMotion.from_dict({**d, "splines": dict(zip(d["joints"], d["splines"]))}))
    assert own.status == listed.status == keyed.status
    assert np.allclose(listed.upper.max(1), own.upper.max(1), atol=0.01 * own.scales.max())
    # knot insertion: the same curve, more pieces
    for s in d["splines"]:
        tck = (np.array(s["knots"]), np.array(s["coefficients"]), 3)
        for x in (0.1234 * motion.duration, 0.5 * motion.duration, 0.77 * motion.duration):
            tck = insert(x, tck)
        s["knots"], s["coefficients"] = tck[0].tolist(), tck[1][: len(tck[0]) - 4].tolist()
    inserted = general[3].certify(SplineMotion.from_dict(d))
    assert inserted.status == own.status and inserted.stats["pieces"] > listed.stats["pieces"]


@pytest.mark.parametrize("degree,n_knots,rest", [(3, 9, True), (5, 8, True), (3, 7, False), (5, 10, False)])
def test_other_planners_splines_are_bounded_soundly(hoap3, certifiers, dense_rows, degree, n_knots, rest):
    _, general = certifiers
    motion = SplineMotion.from_dict(other_planner(degree + n_knots, degree, n_knots, rest))
    cert = general[degree].certify(motion)
    dense = dense_max(dense_rows, motion, cert.cover)
    assert np.all(cert.upper >= dense), "a certified upper bound is below a sampled value"
    attained = np.maximum(dense, cert.lower)  # the lower bounds are rigorous point values (narrow peaks)
    assert np.all((cert.upper - attained) / cert.scales[:, None] <= 0.01)  # tight: within 1 % of each range
    # any order of the joints, with their splines, gives the same bounds
    d = other_planner(degree + n_knots, degree, n_knots, rest)
    order = np.random.default_rng(0).permutation(12)
    shuffled = {**d, "joints": [d["joints"][i] for i in order], "splines": [d["splines"][i] for i in order]}
    assert np.array_equal(general[degree].certify(SplineMotion.from_dict(shuffled)).upper, cert.upper)


def test_urdf_robot_motion_verifies_from_the_command_line(tmp_path, capsys):
    talos = sm.load_robot(talos_urdf(), leg_joints=TALOS_LEGS, soles=TALOS_SOLES)
    motion = sm.Motion(
        robot=talos.description,
        support="right",
        joints=talos.leg_joints,
        trajectory=sm.JointTrajectory(np.zeros((12, 5)), 1.0),
    )
    path = motion.save(tmp_path / "talos.json")
    assert json.loads(path.read_text())["robot"]["urdf"] == talos.urdf_path
    code = main(["verify", str(path)])
    out = capsys.readouterr().out
    assert code in (0, 1) and ("CERTIFIED" in out or "VIOLATED" in out)
    # the same robot as a separate description file with a relative URDF path, splines only
    desc = dict(talos.description)
    (tmp_path / "robots").mkdir()
    link = tmp_path / "robots" / "talos.urdf"
    link.symlink_to(talos.urdf_path)
    desc["urdf"] = "talos.urdf"
    (tmp_path / "robots" / "talos.json").write_text(json.dumps(desc))
    (tmp_path / "splines.json").write_text(json.dumps({**as_file(motion), "robot": None}))
    assert (
        main(["verify", str(tmp_path / "splines.json"), "--robot", str(tmp_path / "robots" / "talos.json")])
        == code
    )


def test_margins_shrink_the_limits(hoap3, tmp_path, capsys):
    motion = random_motion(hoap3, 0, scale=0.01)
    path = motion.save(tmp_path / "m.json")
    cert = sm.certify(hoap3, motion)
    tau_rows = [i for i, k in enumerate(cert.kinds) if k == "tau"]
    worst = min(cert.margins()[tau_rows])  # % of 2·tau_max: headroom h costs h/2 of that range
    assert cert.certified
    only = [
        "--only",
        ",".join(KINDS),
    ]  # this wiggle's free sole dips into the floor: the torques alone are at stake
    assert main(["verify", str(path), *only, "--margin", f"tau={max(0.0, worst * 2 - 0.5):.3f}%"]) == 0
    assert main(["verify", str(path), *only, "--margin", f"tau={worst * 2 + 0.5:.3f}%"]) == 1
    capsys.readouterr()


@pytest.mark.parametrize(
    "change,message",
    [
        (lambda d: d["splines"][3].update(knots=[k * 1.5 for k in d["splines"][3]["knots"]]), "same t"),
        (lambda d: d["splines"][0].update(degree=0), "degree"),
        (lambda d: d["splines"][0]["knots"].reverse(), "non-decreasing"),
        (lambda d: d["splines"][2]["coefficients"].__setitem__(1, float("nan")), "finite"),
        (lambda d: d.update(robot={"urdf": talos_urdf(), "leg_joints": TALOS_LEGS}), "soles"),
        (
            lambda d: d["splines"][0].update(
                knots=[0, 0, d["duration"] / 2, d["duration"], d["duration"]],
                coefficients=[0, 0.1, 0.0],
                degree=1,
            ),
            "jumps",
        ),
        (lambda d: d.update(joints=d["joints"][:11]), "splines for"),
    ],
)
def test_bad_motion_files_are_refused_clearly(hoap3, tmp_path, capsys, change, message):
    d = as_file(random_motion(hoap3, 0))
    change(d)
    (tmp_path / "bad.json").write_text(json.dumps(d))
    assert main(["verify", str(tmp_path / "bad.json")]) == 3
    err = capsys.readouterr().err
    assert err.startswith("error:") and message in err, err
    with pytest.raises(InvalidInput):
        if isinstance(d.get("robot"), dict):
            from safemotion.robot.load import robot_from_description

            robot_from_description(d["robot"])
        else:
            _ = SplineMotion.from_dict(d).exact_pieces
