"""The bundled robots (HOAP-3, Unitree G1, Talos) against Pinocchio, their postures, their MuJoCo models and
a standing replay; the robot description's errors (issue 27)."""

from __future__ import annotations

import json
import re

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import safemotion as sm
from reference import pinocchio_dynamics
from safemotion import io
from safemotion.errors import InvalidInput, InvalidModel, UnknownFrame, UnknownJoint
from safemotion.model.evaluate import Evaluator
from safemotion.robot.identity import model_hash
from safemotion.robot.load import FEET, robot_from_description
from safemotion.simulate.mjcf import mjcf
from safemotion.simulate.replay import Controller, Replay
from safemotion.trajectory.motion import rest_motion
from test_documents import assert_valid

ROBOTS = ("hoap3", "g1", "talos")
G = 9.81


@pytest.fixture(scope="module", params=ROBOTS)
def bundled(request):
    return sm.load_robot(request.param)


def full_state(robot, q) -> tuple[pin.Model, pin.Data, np.ndarray]:
    """The reduced model's data at leg angles `q` (rad, leg_joints order), frames placed, base at 0."""
    model = robot.pin_model
    data = model.createData()
    qf = pin.neutral(model)
    for name, v in zip(robot.leg_joints, q):
        qf[model.joints[model.getJointId(name)].idx_q] = v
    pin.framesForwardKinematics(model, data, qf)
    return model, data, qf


def sole(robot, data, foot) -> pin.SE3:
    return data.oMf[robot.pin_model.getFrameId(robot.sole_frame(foot))]


def test_mass_and_held_posture_match_the_urdf(bundled):
    """Mass and CoM of the reduced model = the full URDF's with the held joints at their angles."""
    full = pin.buildModelFromUrdf(bundled.urdf_path, pin.JointModelFreeFlyer())
    assert bundled.mass == pytest.approx(sum(i.mass for i in full.inertias), rel=1e-12)
    q = np.array(bundled.posture("stand"))
    qf = pin.neutral(full)
    for name, v in [*zip(bundled.leg_joints, q), *bundled.fixed_joints.items()]:
        qf[full.joints[full.getJointId(name)].idx_q] = v
    model, data, qr = full_state(bundled, q)
    assert np.allclose(
        pin.centerOfMass(model, data, qr), pin.centerOfMass(full, full.createData(), qf), atol=1e-12
    )


@pytest.mark.parametrize("support", ["right", "left"])
def test_torques_and_com_match_pinocchio(bundled, support):
    """Our support-rooted RNEA (torques, ground wrench) and CoM against Pinocchio's at random states."""
    rng = np.random.default_rng(4)
    lo, hi = bundled.limit_array("q_min"), bundled.limit_array("q_max")
    q = rng.uniform(lo, hi, (12, 12))
    dq, ddq = rng.uniform(-3, 3, (12, 12)), rng.uniform(-30, 30, (12, 12))
    out = Evaluator.build(bundled, support, native=False).pointwise(q, dq, ddq)
    for i in range(len(q)):
        tau, wrench = pinocchio_dynamics(bundled, support, q[i], dq[i], ddq[i])
        scale = max(1.0, np.abs(wrench).max())
        assert np.abs(out["tau"][i] - tau).max() < 1e-9 * scale
        assert np.abs(out["wrench"][i] - wrench).max() < 1e-9 * scale
        model, data, qf = full_state(bundled, q[i])
        com = sole(bundled, data, support).actInv(pin.centerOfMass(model, data, qf))
        assert np.allclose(out["com"][i], com, atol=1e-12)


def static_double_support(robot, q) -> np.ndarray:
    """|static leg torques| / tau_max standing on both soles (Pinocchio; the least-norm split of the two
    ground wrenches that carries the base)."""
    model, data, qf = full_state(robot, q)
    g = pin.computeGeneralizedGravity(model, data, qf)
    pin.computeJointJacobians(model, data, qf)
    jac = np.vstack(
        [pin.getFrameJacobian(model, data, model.getFrameId(robot.sole_frame(f)), pin.LOCAL) for f in FEET]
    )
    tau = g - jac.T @ np.linalg.lstsq(jac[:, :6].T, g[:6], rcond=None)[0]
    idx = [model.joints[model.getJointId(j)].idx_v for j in robot.leg_joints]
    return np.abs(tau[idx]) / robot.limit_array("tau_max")


def com_margin(robot, foot, xy) -> float:
    """Distance (m) of the point `xy` (sole frame) inside `foot`'s sole rectangle (< 0 outside)."""
    (x0, x1), (y0, y1) = robot.soles[foot]["x"], robot.soles[foot]["y"]
    return min(xy[0] - x0, x1 - xy[0], xy[1] - y0, y1 - xy[1])


def test_stand_has_both_soles_flat_and_the_com_between_them(bundled):
    model, data, qf = full_state(bundled, bundled.posture("stand"))
    right = sole(bundled, data, "right")
    left = right.actInv(sole(bundled, data, "left"))
    assert abs(left.translation[2]) < 1e-9 and np.allclose(left.rotation, np.eye(3), atol=1e-9)
    com = right.actInv(pin.centerOfMass(model, data, qf))
    # between the soles: inside both rectangles' x ranges, between their y ranges
    assert com_margin(bundled, "right", [com[0], 0.0]) > 0.01
    assert bundled.soles["right"]["y"][0] < com[1] < left.translation[1] + bundled.soles["left"]["y"][1]
    assert static_double_support(bundled, bundled.posture("stand")).max() < 0.3


@pytest.mark.parametrize("support", ["right", "left"])
def test_lean_puts_the_com_over_the_sole_within_the_torque_limits(bundled, support):
    """Leaning: the CoM ≥ 2.4 cm inside the support sole, the static single-support torques within the URDF
    limits (HOAP-3 0.83, G1 0.31, Talos 0.56 of them), the other sole still flat where "stand" has it."""
    q = bundled.posture(f"lean_{support}")
    model, data, qf = full_state(bundled, q)
    base = sole(bundled, data, support)
    com = base.actInv(pin.centerOfMass(model, data, qf))
    assert com_margin(bundled, support, com[:2]) > 0.024
    tau, _ = pinocchio_dynamics(bundled, support, np.array(q), np.zeros(12), np.zeros(12))
    assert (np.abs(tau) / bundled.limit_array("tau_max")).max() < 0.9
    other = "left" if support == "right" else "right"
    _, stand_data, _ = full_state(bundled, bundled.posture("stand"))
    placed = base.actInv(sole(bundled, data, other))
    planned = sole(bundled, stand_data, support).actInv(sole(bundled, stand_data, other))
    assert np.allclose(placed.homogeneous, planned.homogeneous, atol=1e-5)


def test_mjcf_mass_com_and_sole_boxes_equal_pinocchio(bundled):
    """The MuJoCo model written from the Pinocchio model: its mass, CoM at "stand" and sole boxes."""
    m = mujoco.MjModel.from_xml_string(mjcf(bundled))
    d = mujoco.MjData(m)
    q = bundled.posture("stand")
    d.qpos[:7] = [0, 0, 0, 1, 0, 0, 0]
    for name, v in zip(bundled.leg_joints, q):
        d.qpos[m.joint(name).qposadr[0]] = v
    mujoco.mj_forward(m, d)
    model, data, qf = full_state(bundled, q)
    assert float(m.body_mass.sum()) == pytest.approx(bundled.mass, rel=1e-9)
    assert np.allclose(d.subtree_com[m.body(model.names[1]).id], pin.centerOfMass(model, data, qf), atol=1e-9)
    for foot in FEET:
        (x0, x1), (y0, y1) = bundled.soles[foot]["x"], bundled.soles[foot]["y"]
        geom = m.geom(f"{foot}_sole")
        assert np.allclose(m.geom_size[geom.id][:2], [(x1 - x0) / 2, (y1 - y0) / 2])
        placement = sole(bundled, data, foot)
        bottom = placement.actInv(d.geom_xpos[geom.id]) - [(x0 + x1) / 2, (y0 + y1) / 2, 0]
        assert np.allclose(bottom, [0, 0, m.geom_size[geom.id][2]], atol=1e-9)  # its bottom face: the sole


def foot_inertia(robot) -> float:
    """The smallest moment of inertia (kg·m²) of a foot about its own joint's axis: what an unloaded foot's
    last joint moves."""
    model = robot.pin_model
    out = []
    for foot in FEET:
        j = model.frames[model.getFrameId(robot.sole_frame(foot))].parentJoint
        body, axis = model.inertias[j], _axis(model, j)
        c = body.lever
        inertia = body.inertia + body.mass * (c @ c * np.eye(3) - np.outer(c, c))
        out.append(float(axis @ inertia @ axis))
    return min(out)


def _axis(model, j) -> np.ndarray:
    return {"JointModelRX": np.eye(3)[0], "JointModelRY": np.eye(3)[1], "JointModelRZ": np.eye(3)[2]}[
        model.joints[j].shortname()
    ]


def hold_gains(robot, dt: float = 1e-4) -> Controller:
    """A PD hold for `robot`: kp = 4 m g h (N·m/rad, h the CoM height standing: HOAP-3's default 100 is 3.9×
    its m g h; a joint PD below m g h cannot hold the robot up), kd = kp · 15 ms but at most I_foot / dt (the
    PD is explicit, once per physics step: above 2 I / dt an unloaded foot's joint chatters — on the G1,
    whose foot has I = 3.9e-4 kg·m² about its roll axis, kd ≤ 3.9 N·m·s/rad at 0.1 ms)."""
    model, data, qf = full_state(robot, robot.posture("stand"))
    h = sole(robot, data, "right").actInv(pin.centerOfMass(model, data, qf))[2]
    kp = 4 * robot.mass * G * h
    return Controller(kp=kp, kd=min(0.015 * kp, foot_inertia(robot) / dt), feed_forward=False)


def test_stands_five_seconds_on_both_feet(bundled):
    """5 s in the "stand" posture on both soles under the replay's PD hold (no feed-forward: the replay's is
    a single-support one, which would carry the whole weight on one sole's edge)."""
    motion = rest_motion(bundled, "right", 1.0, posture=bundled.posture("stand"))
    sim = Replay(bundled).run(motion, hold_gains(bundled), hold_s=4.0)
    base = np.array(sim.to_dict()["trajectory"]["base_pose"])
    t = np.array(sim.to_dict()["trajectory"]["t"])
    assert not sim.fell and sim.torque_ratio_max < 1.0
    # the sag as the PD takes the weight (measured: HOAP-3 1.6 mm, G1 15 mm, Talos 23 mm; 0.5°, 1.5°, 2.0°)
    assert sim.base_tilt_max_deg < 3.0 and np.abs(base[:, :3] - base[0, :3]).max() < 0.03
    late = base[t >= 3.0, :3]  # then a slow, lightly damped sway: 0.04, 7.5, 3.3 mm over the last 2 s
    assert np.abs(late - late[0]).max() < 0.01
    assert sim.loaded_slip_max_mm < 0.1


def test_leaning_hold_with_feed_forward(bundled):
    """2 s leaning on the right sole with the replay's single-support feed-forward (consistent there: the
    CoM is over that sole) and the PD above: drift and tilt within 1 mm and 0.1°."""
    motion = rest_motion(bundled, "right", 0.5, posture=bundled.posture("lean_right"))
    gains = hold_gains(bundled)
    sim = Replay(bundled).run(motion, Controller(kp=gains.kp, kd=gains.kd), hold_s=1.5)
    base = np.array(sim.to_dict()["trajectory"]["base_pose"])
    assert not sim.fell and sim.torque_ratio_max < 1.0
    assert sim.base_tilt_max_deg < 0.1 and np.abs(base[:, :3] - base[0, :3]).max() < 1e-3


def test_replay_gains_scale_from_hoap3s(bundled):
    """The replay's default PD gains (`scaled_gains`): exactly HOAP-3's kp 100, kd 2 on HOAP-3; on another
    robot kp × its mass·leg ratio to HOAP-3, kd × mass·leg^1.5 (the same damping ratio); a replay records the
    gains it used, and its actuators apply them."""
    from safemotion.robot.proportions import proportions
    from safemotion.simulate.replay import HOAP3_MASS_KG, scaled_gains

    kp, kd = scaled_gains(bundled)
    mass, leg = bundled.mass / HOAP3_MASS_KG, proportions(bundled).leg
    assert kp == pytest.approx(100.0 * mass * leg, rel=1e-6)
    assert kd == pytest.approx(2.0 * mass * leg**1.5, rel=1e-6)
    if bundled.name == "hoap3":
        assert (kp, kd) == (100.0, 2.0) and Controller().for_robot(bundled) == Controller(kp=100.0, kd=2.0)
    else:
        assert kp > 1000 and kd > 30  # G1 1044 / 34.7, Talos 3331 / 120
    motion = rest_motion(bundled, "right", 0.05, posture=bundled.posture("lean_right"))
    sim = Replay(bundled).run(motion, Controller(kd=1.5), hold_s=0.0)
    assert (sim.controller["kp"], sim.controller["kd"]) == (kp, 1.5)  # the gain given, the other scaled


def test_actuators_apply_the_law_and_its_clip(bundled):
    """One physics step from a perturbed state: the actuator forces MuJoCo applies are `TorqueLaw`'s torque
    (Γ_ff + kp (q_ref − q) + kd (q̇_ref − q̇), clipped at ±tau_max) at that state, to rounding."""
    from safemotion.simulate.replay import TorqueLaw

    replay = Replay(bundled)
    motion = rest_motion(bundled, "right", 0.5, posture=bundled.posture("lean_right"))
    data = replay.start(motion, np.asarray(bundled.posture("lean_right"), float))
    rng = np.random.default_rng(2)
    q_ref = data.qpos[replay.qpos] + rng.uniform(-0.3, 0.3, 12)
    dq_ref, ff = rng.uniform(-2, 2, 12), rng.uniform(-0.5, 0.5, 12) * replay.tau_max
    for clip in (True, False):
        controller = Controller(clip=clip).for_robot(bundled)
        law = TorqueLaw(controller, replay.tau_max)
        data.qvel[replay.qvel] = rng.uniform(-1, 1, 12)
        q, dq = data.qpos[replay.qpos].copy(), data.qvel[replay.qvel].copy()
        tau, worst, clipped = law(q_ref, dq_ref, ff, q, dq)
        replay._servo(controller)
        data.ctrl[replay.actuators] = law.command(q_ref, dq_ref, ff, out=np.empty(12))
        mujoco.mj_forward(replay.model, data)
        applied = data.actuator_force[replay.actuators]
        assert np.allclose(applied, tau, rtol=1e-12, atol=1e-9 * replay.tau_max.max())
        assert clipped == (clip and worst > 1.0) and worst > 1.0  # the perturbation saturates some joint


# ------------------------------------------------------------------ the robot description file


@pytest.fixture(scope="module")
def g1():
    return sm.load_robot("g1")


def g1_description(g1) -> dict:
    """The G1 as a description file would give it: URDF path, leg joints, soles with their offsets."""
    return {
        "format": io.FORMATS["robot"],
        "urdf": g1.urdf_path,
        "leg_joints": list(g1.leg_joints),
        "soles": {
            f: {k: list(v) if isinstance(v, tuple) else v for k, v in s.items()} for f, s in g1.soles.items()
        },
        "mu": 0.5,
        "motor_coefficient": 0.1,
        "collision_radius": 0.315,
    }


def test_description_file_gives_the_bundled_model(g1, tmp_path):
    desc = assert_valid(g1_description(g1), "robot")
    path = io.write_document(tmp_path / "g1.json", "robot", desc)
    robot = robot_from_description(io.read_document(path, "robot"), tmp_path)
    assert model_hash(robot) == model_hash(g1) and robot.sole_frame("left") == g1.sole_frame("left")
    assert_valid({"format": io.FORMATS["robot"], **robot.description}, "robot")
    again = robot_from_description(json.loads(json.dumps(robot.description)))
    assert model_hash(again) == model_hash(g1)


def test_robot_option_takes_a_description_file(g1, tmp_path, capsys):
    """`--robot ROBOT.json` (a description file) wherever a bundled name goes: the same model as the name;
    a command that needs a shipped library says how to build one for it."""
    from safemotion.cli import main

    path = io.write_document(tmp_path / "my_g1.json", "robot", g1_description(g1))
    assert model_hash(sm.load_robot(str(path))) == model_hash(g1)
    with pytest.raises(InvalidInput, match="settings in the file"):
        sm.load_robot(str(path), mu=0.4)
    assert main(["model", str(path)]) == 0
    assert "g1_29dof" in capsys.readouterr().out
    assert (
        main(["walk", "examples/scene_obstacles_g1.json", "--robot", str(path), "-o", str(tmp_path / "w")])
        == 3
    )
    assert "library build --robot" in capsys.readouterr().err and not (tmp_path / "w").exists()


def edited_urdf(g1, tmp_path, pattern: str, replacement: str, count: int = 0) -> str:
    text = re.sub(pattern, replacement, open(g1.urdf_path).read(), count=count)
    path = tmp_path / "edited.urdf"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize(
    "edit,error,words",
    [
        (lambda d, p: d["leg_joints"].pop(), InvalidInput, "leg_joints must be 12"),
        (lambda d, p: d["leg_joints"].__setitem__(3, "right_shin_joint"), UnknownJoint, "right_shin_joint"),
        (lambda d, p: d["soles"]["left"].update(frame="left_foot_link"), UnknownFrame, "left_foot_link"),
        (lambda d, p: d["soles"]["right"].update(y=[0.0, 0.0]), InvalidInput, "sole 'right' y range"),
        (lambda d, p: d["soles"]["right"].update(offset=[0, 0]), InvalidInput, "soles['right'].offset"),
        (lambda d, p: d.update(mu=0), InvalidInput, "friction coefficient mu"),
    ],
)
def test_bad_description_named(g1, tmp_path, edit, error, words):
    desc = g1_description(g1)
    edit(desc, tmp_path)
    with pytest.raises(error, match=re.escape(words)):
        robot_from_description(desc)


def test_joint_without_effort_limit_needs_an_override(g1, tmp_path):
    desc = g1_description(g1)
    desc["urdf"] = edited_urdf(g1, tmp_path, r'effort="139"', 'effort="0"')  # hips' roll, knees
    with pytest.raises(InvalidModel, match=r"joint 'right_hip_roll_joint' has no usable tau_max"):
        robot_from_description(desc)
    desc["tau_max"] = {f"{s}_{j}_joint": 139.0 for s in ("right", "left") for j in ("hip_roll", "knee")}
    assert robot_from_description(desc).limits["left_knee_joint"]["tau_max"] == 139.0


def test_massless_urdf_refused(g1, tmp_path):
    desc = g1_description(g1)
    desc["urdf"] = edited_urdf(g1, tmp_path, r'<mass value="[^"]*"/>', '<mass value="0"/>')
    with pytest.raises(InvalidModel, match=r"total mass 0\.0 kg; expected > 0"):
        robot_from_description(desc)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["g1", "talos"])
def test_plans_a_certified_step_by_exchange(name):
    """The thesis's step scaled to the robot, planned by exchange under the full contact model: certified,
    its torques within the shrunk limits by Pinocchio's RNEA at 201 instants, its ZMP inside the sole."""
    from safemotion.certify.constraints import DEFAULT_SAFETY
    from safemotion.plan.methods import plan
    from safemotion.plan.problem import Problem
    from safemotion.tasks.step import step_task

    robot = sm.load_robot(name)
    task = step_task(robot, cost="duration", contact="cone", safety=DEFAULT_SAFETY)
    result = plan(Problem.build(robot, task), "exchange")
    assert result.certified and result.certificate.certified
    motion = result.motion
    again = sm.certify(robot, motion, constraints=tuple(task.continuous), safety=DEFAULT_SAFETY)
    assert again.certified
    t = np.linspace(0.0, motion.duration, 201)
    q, dq, ddq = (motion.trajectory.q(t), motion.trajectory.dq(t), motion.trajectory.ddq(t))
    tau_max = robot.limit_array("tau_max")
    (x0, x1), (y0, y1) = robot.soles[task.support]["x"], robot.soles[task.support]["y"]
    for i in range(len(t)):
        tau, wrench = pinocchio_dynamics(robot, task.support, q[i], dq[i], ddq[i])
        assert np.all(np.abs(tau) <= tau_max), (t[i], np.abs(tau) / tau_max)
        zmp = np.array([-wrench[4], wrench[3]]) / wrench[2]  # sole frame, floor at z = 0
        assert wrench[2] > 0 and x0 <= zmp[0] <= x1 and y0 <= zmp[1] <= y1, (t[i], zmp)
