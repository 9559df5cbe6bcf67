"""Physics replay in MuJoCo: the model is the robot (mass, CoM, standing still), every shipped certified
motion stays up with torques clipped at the limits, and the old contact model's motion is caught."""

import json

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import safemotion as sm
from safemotion.certify.certificate import certify
from safemotion.certify.constraints import (
    CONE_KINDS,
    DEFAULT_SAFETY,
    GROUND_TOLERANCE,
    SWING_CLEARANCE,
    TASK_KINDS,
    Safety,
)
from safemotion.cli import main
from safemotion.plan import methods
from safemotion.plan.problem import Problem
from safemotion.simulate.replay import Replay
from safemotion.tasks.kick import kick_task
from safemotion.tasks.step import step_task
from safemotion.trajectory.motion import rest_motion

pytestmark = pytest.mark.slow

STAYS_UP = {"support_yaw_max_deg": 0.5, "support_slip_max_mm": 1.0, "support_tilt_max_deg": 0.5}


@pytest.fixture(scope="module")
def replay(hoap3):
    return Replay(hoap3)


def assert_stays_up(sim):
    assert not sim.fell
    for key, limit in STAYS_UP.items():
        assert getattr(sim, key) <= limit, (key, getattr(sim, key))
    assert sim.controller["clip"] is True


def test_mujoco_model_has_pinocchios_mass_and_com(hoap3, replay):
    m = replay.model
    assert np.sum(m.body_mass) == pytest.approx(hoap3.mass, rel=1e-12)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q_legs = rng.uniform(hoap3.limit_array("q_min"), hoap3.limit_array("q_max")) * 0.5
        motion = rest_motion(hoap3, "right", 1.0, posture=q_legs)
        data = replay.start(motion, q_legs)
        q = pin.neutral(hoap3.pin_model)
        q[:3], q[3:7] = data.qpos[:3], np.r_[data.qpos[4:7], data.qpos[3]]  # MuJoCo wxyz → Pinocchio xyzw
        for name, v in zip(hoap3.leg_joints, q_legs):
            q[hoap3.pin_model.joints[hoap3.pin_model.getJointId(name)].idx_q] = v
        com = pin.centerOfMass(hoap3.pin_model, hoap3.pin_model.createData(), q)
        assert np.allclose(data.subtree_com[0], com, atol=1e-12)
        site = data.site_xpos[replay.sole_site["right"]]
        assert np.allclose(site, 0, atol=1e-12)  # support sole at the world origin


def test_standing_still_for_5_s_does_not_move(hoap3, replay):
    motion = rest_motion(hoap3, "right", 1.0, posture=hoap3.posture("lean_right"))
    sim = replay.run(motion, hold_s=4.0)
    assert_stays_up(sim)
    assert sim.support_slip_max_mm < 0.05 and sim.base_drop_max_mm < 0.5 and sim.tracking_error_max_deg < 0.1


def test_a_push_on_the_pelvis_moves_the_robot_by_its_impulse(hoap3, replay):
    """A 1 N·s push forward for 10 ms on a robot standing on one foot: the pelvis first moves forward at
    about impulse / mass (its legs resist: at most that), a 0 N·s push changes nothing; bad pushes refused."""
    from safemotion.errors import InvalidInput
    from safemotion.simulate.replay import Push

    motion = rest_motion(hoap3, "right", 0.5, posture=hoap3.posture("lean_right"))
    still = replay.run(motion, hold_s=0.0, record_every=10)
    pushed = replay.run(motion, hold_s=0.0, record_every=10, push=Push(0.1, 1.0, 0.0))
    none = replay.run(motion, hold_s=0.0, push=Push(0.1, 0.0))
    assert none.to_dict()["trajectory"] == still.to_dict()["trajectory"]
    t = np.asarray(pushed.to_dict()["trajectory"]["t"])
    x = [np.asarray(s.to_dict()["trajectory"]["base_pose"])[:, 0] for s in (still, pushed)]
    k0, k1 = np.searchsorted(t, 0.1), np.searchsorted(t, 0.12)  # 10 ms after the push ends
    speed = (x[1][k1] - x[0][k1] - (x[1][k0] - x[0][k0])) / (t[k1] - t[k0])
    assert 0.2 * 1.0 / hoap3.mass < speed <= 1.1 * 1.0 / hoap3.mass
    for bad in (
        dict(at_s=-1.0, impulse_ns=1.0),
        dict(at_s=0.0, impulse_ns=-1.0),
        dict(at_s=0.0, impulse_ns=float("nan")),
    ):
        with pytest.raises(InvalidInput, match="push"):
            Push(**bad)


@pytest.fixture(scope="module")
def demo_step(hoap3):
    return methods.exchange(Problem.build(hoap3, step_task(hoap3))).motion


def test_default_min_time_step_stays_up_with_clipped_torques(demo_step, replay, tmp_path):
    assert demo_step.certified and demo_step.task["contact"] == "cone"
    assert (
        Safety.from_dict(demo_step.task["safety"]) == DEFAULT_SAFETY == Safety.parse(DEFAULT_SAFETY.to_text())
    )
    sim = replay.run(demo_step)
    assert_stays_up(sim)
    assert sim.torque_ratio_max < 1  # the headroom is what the tracking corrections use
    # the CLI: public fields of simulation.json, exit 0 when it stayed up
    path = tmp_path / "step.json"
    demo_step.save(path)
    assert main(["simulate", str(path), "-o", str(tmp_path / "sim")]) == 0
    out = json.loads((tmp_path / "sim" / "simulation.json").read_text())
    for key in (
        "fell",
        "support_tilt_max_deg",
        "support_slip_max_mm",
        "support_yaw_max_deg",
        "cop_vs_zmp_rms_mm",
        "tracking_error_max_deg",
        "torque_ratio_max",
        "impact_error_mm",
        "controller",
        "model",
    ):
        assert key in out
    assert out["fell"] is False and (tmp_path / "sim" / "simulation.png").stat().st_size > 0


def test_verdict_unchanged_at_half_the_timestep(hoap3, demo_step):
    from safemotion.simulate.mjcf import PhysicsOptions

    sim = Replay(hoap3, PhysicsOptions(timestep_s=5e-5)).run(demo_step)
    assert_stays_up(sim)


def test_energy_step_stays_up(hoap3, replay):
    motion = methods.exchange(Problem.build(hoap3, step_task(hoap3, cost="energy"))).motion
    assert motion.certified
    assert_stays_up(replay.run(motion))


def test_kick_heel_stays_above_the_floor_and_meets_the_ball_in_physics(hoap3, replay):
    motion = methods.exchange(Problem.build(hoap3, kick_task(hoap3, x=0.01, h=0.03))).motion
    assert motion.certified
    ev = sm.Evaluator.build(hoap3, "right")
    t = np.linspace(0, motion.duration, 20_000)
    out = ev.at_times(motion, t)
    w = motion.trajectory.basis.window(t / motion.duration)
    assert np.all(w[(t > motion.duration / 3) & (t < 2 * motion.duration / 3)] >= 0.66)
    p, r = out["swing_position"], out["swing_rotation"]
    (x0, x1), (y0, y1) = hoap3.soles["left"]["x"], hoap3.soles["left"]["y"]
    for cx, cy in ((x0, y0), (x0, y1), (x1, y0), (x1, y1)):
        z = p[:, 2] + r[:, 6] * cx + r[:, 7] * cy
        assert np.all(z >= SWING_CLEARANCE * w - GROUND_TOLERANCE * (1 - w))
        assert np.all(
            z[w >= 0.66] >= 0.66 * SWING_CLEARANCE - 0.34 * GROUND_TOLERANCE
        )  # mid-swing: off the floor
    sim = replay.run(motion)
    assert_stays_up(sim)
    assert sim.swing_floor_force_mid_max_n == 0.0  # mid-swing the heel does not touch the floor in physics
    assert abs(sim.impact_speed_m_s - motion.task["impact"]["velocity_m_s"][0]) <= 0.05
    assert sim.impact_error_mm < 1.0


def test_thesis_min_time_step_is_caught_by_the_cone_and_by_physics(hoap3, replay):
    old = methods.exchange(Problem.build(hoap3, step_task(hoap3, contact="thesis", safety=Safety()))).motion
    assert old.certified  # under the rows it was planned with
    cone = certify(hoap3, old, CONE_KINDS + TASK_KINDS)
    assert cone.violated
    assert any(v["constraint"].startswith("cone_yaw") for v in cone.violations(proven=True))
    sim = replay.run(old)
    assert sim.fell or sim.support_yaw_max_deg > 0.5


def test_replanned_kicks_from_the_atlas_stay_up(hoap3, replay):
    from safemotion.replan.kick import Atlas, Replanner, default_atlas_path

    replanner = Replanner(hoap3, Atlas.load(default_atlas_path()))
    for x, h in (
        (0.0, 0.03),
        (0.03, 0.03),
        (0.01, 0.025),
        (-0.01, 0.02),
        (0.05, 0.037),
    ):  # + the covered corners
        motion = replanner.motion(replanner.solve(x, h), x, h)
        sim = replay.run(motion)
        assert_stays_up(sim)
        assert sim.impact_error_mm < 2.0 and abs(sim.impact_speed_m_s - 0.5) <= 0.05


def test_simulate_refuses_bad_options(tmp_path, demo_step, capsys):
    path = demo_step.save(tmp_path / "m.json")
    with pytest.raises(SystemExit) as exc:  # a bad flag: a usage error at parse time
        main(["simulate", str(path), "--timestep-ms", "0", "-o", str(tmp_path / "x")])
    assert exc.value.code == 2 and "--timestep-ms" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
    assert mujoco.__version__  # the engine the replay reports


def test_urdf_carries_simple_geometry_with_the_documented_soles(hoap3):
    geometry = pin.buildGeomFromUrdf(hoap3.pin_model, hoap3.urdf_path, pin.GeometryType.COLLISION)
    assert geometry.ngeoms >= 20  # every link has a shape
    for foot in ("right", "left"):
        frame = hoap3.pin_model.getFrameId(hoap3.soles[foot]["frame"])
        plates = [g for g in geometry.geometryObjects if g.parentFrame == frame]
        assert len(plates) == 1
        half = np.asarray(plates[0].geometry.halfSide)
        centre = plates[0].placement.translation - hoap3.pin_model.frames[frame].placement.translation
        (x0, x1), (y0, y1) = hoap3.soles[foot]["x"], hoap3.soles[foot]["y"]
        assert np.allclose(2 * half[:2], [x1 - x0, y1 - y0]) and np.allclose(
            centre[:2], [(x0 + x1) / 2, (y0 + y1) / 2]
        )
        assert np.isclose(centre[2] - half[2], 0.0)  # bottom face on the sole plane


def test_a_splines_only_file_replays_like_the_same_motion(demo_step, replay):
    from safemotion.trajectory.spline import SplineMotion

    d = demo_step.to_dict()
    splines = SplineMotion.from_dict({k: d[k] for k in ("robot", "support", "joints", "splines")})
    a, b = replay.run(demo_step), replay.run(splines)
    assert a.fell == b.fell and abs(a.support_yaw_max_deg - b.support_yaw_max_deg) < 1e-6
    assert abs(a.torque_ratio_max - b.torque_ratio_max) < 1e-6
