"""The step libraries shipped for the Unitree G1 and Talos (issue 27): built by `safemotion library build
--robot NAME`, re-proven here from their files, their pelvis kept steady, and replayed in MuJoCo with each
robot's own model and gains (every step by `tools/replay_library.py`, a sample of five here: straight,
turned, beside, turned beside, and L4-R2, whose unbounded Talos transfer tilted the pelvis 21°)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import safemotion as sm
from safemotion.certify.constraints import Safety
from safemotion.library.store import Library
from safemotion.model.evaluate import motion_values
from safemotion.robot.proportions import proportions
from safemotion.robot.registry import bundled
from safemotion.robot.workspace import Workspace
from safemotion.simulate.replay import FALL_DROP_M, FALL_TILT_DEG, Replay
from safemotion.tasks.postures import step_graph
from safemotion.tasks.walk import pelvis_pose

SHIPPED = [n for n in ("g1", "talos") if bundled(n).step_library.is_dir()]
SAMPLE = ("R1-L1", "L2-R1", "R4-L3", "L3-R4", "L4-R2")


@pytest.fixture(scope="module", params=SHIPPED)
def shipped(request):
    robot = sm.load_robot(request.param)
    return robot, Library.load(bundled(request.param).step_library, robot)


def test_every_step_of_the_graph_is_certified_or_says_why(shipped):
    robot, lib = shipped
    assert set(lib.steps) == set(step_graph()) and not lib.demoted
    missing = {n: e.get("reason") for n, e in lib.steps.items() if not e.get("certified")}
    assert all(missing.values()), missing  # a step not certified states its reason
    assert len(missing) <= 4, missing


def test_the_pelvis_stays_steady_in_every_shipped_motion(shipped):
    """200 samples a motion: the pelvis's tilt from upright and its drop below the lower of its two end
    heights within the robot's bounds (`pelvis_steady`, planned at τ = 0.1 … 0.9 only: Talos 10° and 45 mm,
    measured ≤ 10.28° and 44.3 mm between those instants) and, for every robot, well inside what the replay
    calls a fall (20°; 3 cm × the leg ratio: Talos 97 mm, G1 83 mm; the G1's plans, unbounded, reach 14.24°
    and 31.8 mm below their start)."""
    robot, lib = shipped
    ws, tilt_max, drop_max = Workspace(robot), 0.0, 0.0
    for name in lib.steps:
        for part in ("swing", "transfer"):
            motion = lib.motion(name, part)
            q = motion_values(robot, motion, np.linspace(0.0, motion.duration, 200), ws)["q"]
            pose = pelvis_pose(robot, motion.support)
            cosine, height = np.array([np.asarray(pose(qi)).ravel() for qi in q]).T
            tilt = math.degrees(math.acos(min(1.0, cosine.min())))
            drop = min(height[0], height[-1]) - height.min()
            if robot.pelvis_tilt_max is not None:
                assert tilt <= math.degrees(robot.pelvis_tilt_max) + 0.5, (name, part, tilt)
            if robot.pelvis_drop_max is not None:
                assert drop <= robot.pelvis_drop_max + 0.002, (name, part, drop)
            tilt_max, drop_max = max(tilt_max, tilt), max(drop_max, height[0] - height.min())
    assert tilt_max < FALL_TILT_DEG - 5.0, tilt_max
    assert drop_max < FALL_DROP_M * proportions(robot).leg / 1.5, drop_max


@pytest.mark.slow
def test_every_shipped_motion_recertifies_from_its_file(shipped):
    robot, lib = shipped
    ws, done = Workspace(robot), set()
    for name, entry in lib.steps.items():
        if not entry.get("certified"):
            continue
        for part in ("swing", "transfer"):
            if entry[part] in done:
                continue
            done.add(entry[part])
            motion = lib.motion(name, part)
            cert = sm.certify(
                robot,
                motion,
                constraints=tuple(motion.task["continuous"]),
                safety=Safety.from_dict(motion.task["safety"]),
                workspace=ws,
            )
            assert cert.certified, (robot.name, name, part, cert.violations()[:3])


@pytest.mark.slow
@pytest.mark.parametrize("name", SAMPLE)
def test_sampled_steps_replay_in_physics(shipped, name):
    """No fall, each sole slips ≤ 1 mm while it carries ≥ 5 % of the weight, the swing lands ≤ 1 cm and 3°
    from the plan, the torque demand ≤ 1.0 × the limit (issue 27's bounds)."""
    robot, lib = shipped
    if not lib.steps[name].get("certified"):
        pytest.skip(f"{name} is not in {robot.name}'s library: {lib.steps[name].get('reason')}")
    sim = Replay(robot).run([lib.motion(name, "swing"), lib.motion(name, "transfer")])
    assert not sim.fell
    assert max(sim.support_slip_loaded_max_mm, sim.placed_slip_loaded_max_mm) <= 1.0
    assert sim.landing_error_mm <= 10.0 and sim.landing_yaw_error_deg <= 3.0
    assert sim.torque_ratio_max <= 1.0
