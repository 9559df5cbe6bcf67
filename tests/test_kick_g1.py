"""The kick on another robot than HOAP-3 (issue 27 item 5): HOAP-3's kick scaled by the robot's proportions
(`tasks.kick.kick_scale`; HOAP-3's bit for bit the thesis's), planned and certified on the Unitree G1 and
replayed in MuJoCo; its shipped atlas re-proven from the file, re-planned inside a box and certified; ball
positions outside the robot's ranges refused by name."""

from __future__ import annotations

import math

import numpy as np
import pytest

import safemotion as sm
from safemotion.cli import main
from safemotion.errors import InvalidInput
from safemotion.plan import methods
from safemotion.plan.problem import Problem
from safemotion.replan.kick import (
    ATLAS_POSITIONS,
    COVERAGE_RECTANGLE,
    Atlas,
    Replanner,
    atlas_layout,
    box_duration,
    certified,
    default_atlas_path,
)
from safemotion.robot.proportions import proportions
from safemotion.simulate.replay import Replay
from safemotion.tasks.kick import kick_scale, kick_task


@pytest.fixture(scope="module")
def g1():
    return sm.load_robot("g1")


@pytest.fixture(scope="module")
def g1_atlas():
    return Atlas.load(default_atlas_path("g1"))


@pytest.fixture(scope="module")
def g1_replanner(g1, g1_atlas):
    return Replanner(g1, g1_atlas)


def test_hoap3_kick_is_the_thesis_s_bit_for_bit(hoap3):
    s = kick_scale(hoap3)
    assert (s.leg, s.ball_diameter, s.x, s.h, s.speed) == (1.0, 0.06, 0.01, 0.03, 0.5)
    assert s.x_range == (-1.0, 1.0) and s.h_range == (0.0, 0.06)
    scaled, thesis = kick_task(hoap3), kick_task(hoap3, 0.01, 0.03, speed=0.5, ball_diameter=0.06)
    assert scaled.parameters == thesis.parameters and scaled.impact == thesis.impact
    assert box_duration(hoap3) == 1.5
    layout = atlas_layout(hoap3)
    assert layout.positions == ATLAS_POSITIONS and layout.rectangle == COVERAGE_RECTANGLE
    assert Replanner(hoap3, Atlas.load(default_atlas_path())).ball_diameter == 0.06


def test_g1_kick_is_hoap3_s_scaled_by_its_proportions(g1):
    s, p = kick_scale(g1), proportions(g1)
    assert s.leg == p.leg and 2.7 < s.leg < 2.8
    assert s.ball_diameter == 0.06 * s.leg and s.x == 0.01 * s.leg and s.h == 0.03 * s.leg  # lengths × leg
    assert s.speed == 0.5 * p.time and math.isclose(s.speed, 0.5 * math.sqrt(s.leg), rel_tol=1e-8)  # Froude
    assert s.x_range == (-s.leg, s.leg) and s.h_range == (0.0, s.ball_diameter)
    assert math.isclose(box_duration(g1), 1.5 * math.sqrt(s.leg), rel_tol=1e-8)
    task = kick_task(g1)
    assert task.parameters["ball_diameter_m"] == s.ball_diameter and task.impact["velocity_m_s"][0] == s.speed


def test_kick_help_states_the_scaling_it_applies(g1, capsys):
    with pytest.raises(SystemExit):
        main(["kick", "plan", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "HOAP-3: default 1, -100 … 100;" in text and "HOAP-3: default 3, in (0, 6)" in text
    assert f"×{proportions(g1).leg:.3f} on g1" in text  # the ratio the help names is the model's


@pytest.mark.slow
def test_g1_kick_is_certified_from_its_file_and_meets_the_ball_in_physics(g1, tmp_path):
    """The default G1 kick (ball 16.5 cm, 2.76 cm ahead, hit 8.27 cm up at 0.83 m/s) planned under the full
    contact model, re-proven from the file it is saved to, then replayed: no fall, the support sole slips
    ≤ 1 mm and turns ≤ 0.5°, the contact point at T/2 within 1 mm of the target at the planned speed."""
    motion = methods.exchange(Problem.build(g1, kick_task(g1))).motion
    assert motion.certified and motion.task["contact"] == "cone" and "cone" in motion.task["continuous"]
    saved = sm.Motion.load(motion.save(tmp_path / "kick.json")).for_robot(g1)
    assert saved.certified and sm.certify(g1, saved).certified
    sim = Replay(g1).run(saved)
    assert not sim.fell and sim.controller["clip"] is True
    assert sim.support_slip_loaded_max_mm <= 1.0 and sim.support_yaw_max_deg <= 0.5
    assert sim.support_tilt_max_deg <= 0.5 and sim.torque_ratio_max <= 1.0
    assert sim.impact_error_mm <= 1.0
    assert abs(sim.impact_speed_m_s - kick_scale(g1).speed) <= 0.05 * math.sqrt(kick_scale(g1).leg)


@pytest.mark.slow
def test_shipped_g1_atlas_reproves_from_its_file(g1, g1_atlas, g1_replanner):
    """Every box re-proven (its centre certified again, its slopes enclosed again) and the coverage map of
    its rectangle proven again with no hole, from the file."""
    from safemotion.replan.box import BoxCertifier
    from safemotion.replan.coverage import coverage_map

    s = kick_scale(g1)
    assert (g1_atlas.robot, g1_atlas.speed, g1_atlas.ball_diameter) == ("g1", s.speed, s.ball_diameter)
    assert g1_atlas.duration == box_duration(g1) and not g1_replanner.unbound
    e = g1_atlas.entries[0]
    problem = Problem.build(g1, kick_task(g1, e.x_m, e.h_m, g1_atlas.support, duration=g1_atlas.duration))
    bc = BoxCertifier(problem.certifier, e.box.indices)
    for e in g1_atlas.entries:
        box = e.box
        assert np.array_equal(box.indices, bc.indices) and np.all(box.lower_offset > 0)
        cert = bc.certificate(bc.centre_bounds(box.centre), box.lower_offset, box.upper_offset, box.centre)
        assert cert.certified, (e.x_m, e.h_m)
    (x0, x1), (h0, h1) = atlas_layout(g1).rectangle
    stored = g1_atlas.coverage
    assert stored.complete and (stored.x[0], stored.x[-1], stored.h[0], stored.h[-1]) == (x0, x1, h0, h1)
    proven = coverage_map(g1_replanner, (x0, x1), (h0, h1), hint=stored)
    assert proven.complete and proven.bound.max() <= 1e-4


@pytest.mark.slow
def test_g1_replans_inside_its_boxes_certified(g1, g1_replanner):
    from reference import sole_points

    (x0, x1), (h0, h1) = atlas_layout(g1).rectangle
    rng = np.random.default_rng(2)
    balls = [(x0, h0), (x1, h1), (0.0276, 0.0827)] + list(zip(rng.uniform(x0, x1, 3), rng.uniform(h0, h1, 3)))
    contact = g1_replanner.target(0.0276, 0.0827)[0]
    for x, h in balls:
        r = g1_replanner.solve(float(x), float(h))
        assert r.entry.box.certified and r.entry.box.contains(r.x)
        point = sole_points(g1, "right", g1_replanner.joint_angles(r.x)[None], contact)[0]
        assert np.linalg.norm(point - g1_replanner.target(float(x), float(h))[1]) <= 1e-4
    motion, proof = certified(g1, g1_replanner.motion(r, float(x), float(h)), g1_replanner.workspace)
    assert proof.certified and motion.certified


@pytest.mark.slow
def test_kick_replan_cli_on_g1(tmp_path, capsys):
    out = tmp_path / "rp"
    assert (
        main(
            [
                "kick",
                "replan",
                "--robot",
                "g1",
                "--x-cm",
                "3.1",
                "--h-cm",
                "8.4",
                "--no-report",
                "-o",
                str(out),
            ]
        )
        == 0
    )
    assert "CERTIFIED" in capsys.readouterr().out
    motion = sm.Motion.load(out / "motion.json")
    assert motion.certified and "inside a proven box" in motion.solver["method"]
    assert motion.task["ball_diameter_m"] == kick_scale(sm.load_robot("g1")).ball_diameter


@pytest.mark.parametrize(
    "argv,words",
    [
        (
            ["kick", "plan", "--robot", "g1", "--h-cm", "17"],
            "--h-cm 17 cm is outside g1's range of impact heights",
        ),
        (
            ["kick", "box", "--robot", "g1", "--x-cm", "300"],
            "--x-cm 300 cm is outside g1's range of ball positions",
        ),
        (["kick", "replan", "--robot", "g1", "--x-cm", "3", "--h-cm", "16.6"], "on its ball of 16.54 cm"),
        (["kick", "plan", "--h-cm", "7"], "--h-cm 7 cm is outside hoap3's range of impact heights (0, 6) cm"),
        (
            ["plan", "kick", "--x-cm", "-150"],
            "--x-cm -150 cm is outside hoap3's range of ball positions [-100",
        ),
        (
            ["kick", "replan", "--robot", "talos", "--x-cm", "3", "--h-cm", "9"],
            "no kick atlas is shipped for 'talos'",
        ),
        (
            [
                "kick",
                "replan",
                "--robot",
                "g1",
                "--atlas",
                str(default_atlas_path()),
                "--x-cm",
                "1",
                "--h-cm",
                "3",
            ],
            "an atlas for 'hoap3', not --robot 'g1'",
        ),
    ],
)
def test_kick_positions_outside_the_robot_s_range_are_refused_by_name(argv, words, tmp_path, capsys):
    out = tmp_path / "never"
    assert main(argv + ["-o", str(out)]) == 3
    err = capsys.readouterr().err
    assert words in err, err
    assert not out.exists()


def test_kick_scale_check_names_the_values(g1):
    s = kick_scale(g1)
    s.check(s.x, s.h)
    for x, h, words in ((3.0, 0.08, "kick x 300 cm"), (0.03, 0.0, "kick h 0 cm"), (0.03, math.nan, "finite")):
        with pytest.raises(InvalidInput, match=words):
            s.check(x, h)
