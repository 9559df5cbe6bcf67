"""Certificates for every robot within the model's uncertainty: sound against 200 robots drawn from the box
(perturbed Pinocchio models, dense check with Pinocchio's own RNEA), the nominal bound inside the robust one,
the parameter that hurts most reported, the command line."""

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

import safemotion as sm
from reference import pinocchio_dynamics
from safemotion.certify.constraints import cone_rows
from safemotion.certify.uncertainty import Uncertainty, certify_uncertain
from safemotion.cli import main
from safemotion.errors import InvalidInput
from safemotion.robot.tree import support_tree
from test_certify import random_motion

BOX = Uncertainty(mass=0.05, com_m=0.005, mu=(0.4, 0.6))


def perturbed(robot, theta: np.ndarray):
    """`robot` with each body's mass × (1 + δm), CoM + δc, inertia about the CoM × (1 + δm): θ laid out as in
    `model.quantities.inertial_parameters` (tree bodies, then the root)."""
    tree = support_tree(robot, "right")
    names = [b.name for b in tree.bodies] + [tree.root_name]
    model = robot.pin_model.copy()
    for k, name in enumerate(names):
        j = model.getJointId(name)
        old = model.inertias[j]
        dm, dc = theta[4 * k], theta[4 * k + 1 : 4 * k + 4]
        model.inertias[j] = pin.Inertia(old.mass * (1 + dm), old.lever + dc, old.inertia * (1 + dm))
    return dataclasses.replace(robot, pin_model=model)


@pytest.fixture(scope="module")
def motion(hoap3):
    return random_motion(hoap3, 0, scale=0.01, duration=1.5)


@pytest.fixture(scope="module")
def robust(hoap3, motion):
    return certify_uncertain(hoap3, motion, BOX)


def test_robust_certificate_holds_for_200_sampled_robots(hoap3, motion, robust):
    cert, _ = robust
    assert cert.certified
    rng = np.random.default_rng(5)
    lo, hi = (
        -np.tile([BOX.mass, BOX.com_m, BOX.com_m, BOX.com_m], 13),
        np.tile([BOX.mass, BOX.com_m, BOX.com_m, BOX.com_m], 13),
    )
    t = np.linspace(0, motion.duration, 240)
    state = [motion.trajectory.evaluate(t, d) for d in range(3)]
    sole, mu = hoap3.soles["right"], BOX.mu[0]
    tau_rows = [i for i, k in enumerate(cert.kinds) if k == "tau"]
    cone_idx = [i for i, k in enumerate(cert.kinds) if k == "cone"]
    interval = np.clip(np.searchsorted(cert.cover, t, side="right") - 1, 0, cert.cover.size - 2)
    bound = cert.upper[:, interval]  # (rows, instants): the bound of each instant's interval
    worst = -np.inf
    for n in range(200):
        theta = np.where(rng.random(lo.size) < 0.5, lo, hi) if n < 40 else rng.uniform(lo, hi)  # corners too
        robot = perturbed(hoap3, theta)
        values = np.array(
            [
                np.concatenate([tau, cone])
                for tau, cone in (
                    (
                        lambda tw: (
                            np.ravel(
                                [
                                    [
                                        tw[0][j] - hoap3.limits[name]["tau_max"],
                                        -hoap3.limits[name]["tau_max"] - tw[0][j],
                                    ]
                                    for j, name in enumerate(hoap3.leg_joints)
                                ]
                            ),
                            [e for e, _, _ in cone_rows(np.asarray(tw[1]), sole, mu)],
                        )
                    )(pinocchio_dynamics(robot, "right", state[0][k], state[1][k], state[2][k]))
                    for k in range(t.size)
                )
            ]
        )
        rows = tau_rows + cone_idx
        excess = values.T - bound[rows]
        worst = max(worst, float(np.max(excess / cert.scales[rows, None])))
        assert np.all(values.T <= bound[rows]), f"robot {n} exceeds a robust bound"
        assert np.all(values <= 0), f"robot {n} violates a constraint the robust certificate proves"
    assert worst < 0


def test_nominal_bound_lies_inside_the_robust_one_and_the_worst_parameter_is_named(robust):
    cert, sensitivity = robust
    assert np.all(cert.upper.max(axis=1) >= np.array(cert.stats["nominal_upper"]))
    assert sensitivity and sensitivity[0]["parameter"].split("[")[0] in ("mass", "com_x", "com_y", "com_z")
    assert sensitivity[0]["effect_pct"] > 0


def test_verify_uncertain_from_the_command_line(motion, tmp_path, capsys):
    path = motion.save(tmp_path / "m.json")
    assert (
        main(["verify", str(path), "--uncertain", "mass=5%,com=5mm,mu=0.4..0.6"]) == 1
    )  # its free sole dips 0.85
    assert "floor[" in capsys.readouterr().out  # mm into the floor
    only = ["--only", "q,dq,tau,cone,fz,collision"]  # what the inertial parameters move: labelled partial
    assert main(["verify", str(path), *only, "--uncertain", "mass=5%,com=5mm,mu=0.4..0.6"]) == 0
    out = capsys.readouterr().out
    assert "PARTIAL" in out and "hurts most" in out
    assert main(["verify", str(path), *only, "--uncertain", "mass=50%,com=30mm"]) != 0  # far too uncertain
    assert main(["verify", str(path), "--uncertain", "mass=5"]) == 3
    with pytest.raises(InvalidInput):
        Uncertainty.parse("inertia=3%")


@pytest.mark.slow
def test_plan_uncertain_gives_a_motion_certified_for_the_family(hoap3, tmp_path, capsys):
    out = tmp_path / "robust"
    assert (
        main(
            [
                "plan",
                "step",
                "--cost",
                "energy",
                "--uncertain",
                "mass=2%,com=2mm,mu=0.45..0.55",
                "-o",
                str(out),
            ]
        )
        == 0
    )
    motion = sm.Motion.load(out / "motion.json")
    assert motion.certified and motion.task["uncertainty"]["mass"] == 0.02
    assert main(["verify", str(out / "motion.json")]) == 0  # re-verified for the family it was planned for
    assert "hurts most" in capsys.readouterr().out
    rng = np.random.default_rng(2)
    radius = np.tile([0.02, 0.002, 0.002, 0.002], 13)
    t = np.linspace(0, motion.duration, 120)
    state = [motion.trajectory.evaluate(t, d) for d in range(3)]
    limits = 0.9 * hoap3.limit_array("tau_max")  # the default 10 % headroom
    for _ in range(50):
        robot = perturbed(hoap3, rng.uniform(-radius, radius))
        for k in range(t.size):
            tau, wrench = pinocchio_dynamics(robot, "right", state[0][k], state[1][k], state[2][k])
            assert np.all(np.abs(tau) <= limits)
            assert all(e <= 0 for e, _, _ in cone_rows(np.asarray(wrench), hoap3.soles["right"], 0.45, 0.005))


def test_uncertain_certificate_of_a_splines_only_file_matches_the_family_one(hoap3, motion, robust, tmp_path):
    from safemotion.trajectory.spline import SplineMotion

    d = motion.to_dict()
    splines = SplineMotion.from_dict({k: d[k] for k in ("robot", "support", "joints", "splines")})
    cert, sensitivity = certify_uncertain(hoap3, splines, BOX)
    family, _ = robust
    assert cert.status == family.status == "certified" and sensitivity
    assert np.allclose(cert.upper.max(axis=1), family.upper.max(axis=1), atol=0.01 * cert.scales.max())
    (tmp_path / "s.json").write_text(
        __import__("json").dumps({k: d[k] for k in ("robot", "support", "joints", "splines")})
    )
    # the same kinds from the command line (`--only`: labelled partial) ...
    assert (
        main(
            [
                "verify",
                str(tmp_path / "s.json"),
                "--uncertain",
                "mass=5%,com=5mm,mu=0.4..0.6",
                "--only",
                "q,dq,tau,cone,fz,collision",
            ]
        )
        == 0
    )
    # ... while by default another planner's splines must also keep the swing sole above the floor, which this
    # random wiggle near standing (both soles on the floor) does not
    assert main(["verify", str(tmp_path / "s.json"), "--uncertain", "mass=5%,com=5mm,mu=0.4..0.6"]) == 1
