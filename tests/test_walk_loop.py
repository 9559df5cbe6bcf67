"""Walking and following with MuJoCo in the loop (issue 28 item 6): each next step is planned from where
the simulated robot stands, so the world landing error is one step's, not the sum of all before it; the
walk file the loop writes replays in one run with the same physics."""

import json
import math
from dataclasses import dataclass

import numpy as np
import pytest
from shapely.geometry import Polygon

from safemotion.cli import default_library_path, main
from safemotion.library.store import Library
from safemotion.navigate import collision as C
from safemotion.navigate.footsteps import StepSet, compose
from safemotion.navigate.scene import load_scene, scene_from_dict
from test_documents import assert_valid


@dataclass
class Plan:
    moves: list
    poses: list


SCENE = {
    "format": "safemotion.scene/1",
    "robot": "hoap3",
    "start": {"support": "right", "x": 0.0, "y": 0.0, "yaw_deg": 0.0},
    "goal": {"x": 0.45, "y": 0.05, "tolerance_m": 0.03},
    "obstacles": [{"x": 0.25, "y": 0.12, "length": 0.08, "width": 0.08, "yaw_deg": 20.0}],
    "margin_m": 0.01,
}


@pytest.fixture(scope="module")
def steps(hoap3):
    return StepSet(hoap3, Library.load(default_library_path(), hoap3))


def check_steps_from_actual_poses(steps, scene, plan, planned):
    """Independently (shapely): every step, taken from the support sole's simulated pose, lands and sweeps
    clear of the inflated obstacles, and its planned landing is that pose composed with the step."""
    obstacles = [Polygon(c) for c in C.corners(scene.inflated)]
    for move, pose, want in zip(plan.moves, plan.poses, planned):
        assert np.allclose(want, compose(pose, move.placement))
        shapes = np.vstack([steps.footprint(move.landed, want)[None], steps.swept_world(move, pose)])
        for poly in (Polygon(c) for c in C.corners(shapes)):
            assert not any(poly.intersects(o) for o in obstacles), move.name


@pytest.mark.slow
def test_a_walk_in_the_loop_lands_where_each_step_was_planned_and_replays_the_same(steps, tmp_path, capsys):
    scene_path = tmp_path / "scene.json"
    scene_path.write_text(json.dumps(SCENE))
    out = tmp_path / "walk"
    assert main(["walk", str(scene_path), "--in-the-loop", "-o", str(out), "--no-report"]) == 0
    printed = capsys.readouterr()
    assert "landed" in printed.err and "stayed up" in printed.out
    footsteps = assert_valid(out / "footsteps.json", "footsteps")
    loop = footsteps["in_the_loop"]
    errors = np.array(loop["landing_error_mm"])
    assert len(errors) == len(footsteps["steps"]) >= 6 and errors.max() <= 3.0
    # the world pose each step stood on is where the simulated sole was: the plan follows the robot
    for step, landed in zip(footsteps["steps"][1:], loop["landed"]):
        assert math.hypot(*(np.array(step["support_pose"][:2]) - landed[:2])) <= 1.5e-3  # + the transfer
    moves = {m.name: m for ms in steps.moves.values() for m in ms}
    taken = footsteps["steps"]
    plan = Plan([moves[x["step"]] for x in taken], [x["support_pose"] for x in taken])
    check_steps_from_actual_poses(steps, scene_from_dict(SCENE), plan, loop["planned_landings"])
    final = footsteps["steps"][-1]["landing_pose"]
    assert math.hypot(final[0] - SCENE["goal"]["x"], final[1] - SCENE["goal"]["y"]) <= 0.03
    # replayed as one run from the walk file alone: the same physics, so the same landings
    sim = json.loads((out / "simulation.json").read_text())
    replayed = [x["error_mm"] for x in sim["landings"]]
    assert np.allclose(replayed, errors, atol=1e-6), (replayed, errors)
    assert not sim["fell"] and sim["loaded_slip_max_mm"] <= 1.0 and sim["torque_ratio_max"] <= 1.0


@pytest.mark.slow
def test_following_in_the_loop_reaches_the_moving_target(steps):
    from safemotion.navigate.follow import follow
    from safemotion.simulate.loop import Carrier

    scene = load_scene("examples/scene_follow.json")
    carry = Carrier(steps, scene)
    run = follow(steps, scene, carry=carry)
    assert run.reached and len(run.plan.moves) >= 10
    check_steps_from_actual_poses(steps, scene, run.plan, carry.planned)
    assert carry.landing_errors_mm.max() <= 3.0
    # the target is read at the simulated time: the durations of the steps the physics carried out
    assert np.isclose(carry.physics_s, sum(m.duration_s for m in run.plan.moves), atol=1e-3)
    feet = [run.plan.poses[-1][:2], run.plan.poses[-2][:2]]
    assert min(math.hypot(*(f - run.targets[-1])) for f in feet) <= scene.tolerance_m


def test_a_pushed_robot_in_the_loop_is_the_one_the_replay_pushes(steps):
    """A push on the pelvis (1 N·s sideways) while the loop carries three steps: the loop's landings are the
    ones `Replay.run` measures with the same push (the same physics), and differ from the unpushed ones."""
    from safemotion.navigate.footsteps import Plan as FootstepPlan
    from safemotion.navigate.walk import walk_dict, walk_motions, walk_placements
    from safemotion.simulate.loop import Carrier
    from safemotion.simulate.replay import Push, Replay

    scene = scene_from_dict({**SCENE, "obstacles": []})
    replay, push = Replay(steps.robot), Push(at_s=1.5, impulse_ns=1.0, direction_deg=90.0, duration_s=0.05)
    carry, pose, name = Carrier(steps, scene, replay, push=push), np.zeros(3), "L4"
    moves, poses = [], [pose]
    for _ in range(3):
        move = steps.moves[name][0]
        pose, name = carry(pose, move), move.end
        moves.append(move)
        poses.append(pose)
    d = json.loads(json.dumps(walk_dict(steps, scene, FootstepPlan(moves, poses, 0.0, "by hand", 0, 0.0))))
    motions, _ = walk_motions(d)
    pushed = [x["error_mm"] for x in replay.run(motions, placements=walk_placements(d), push=push).landings]
    calm = [x["error_mm"] for x in replay.run(motions, placements=walk_placements(d)).landings]
    assert np.allclose(pushed, carry.landing_errors_mm, atol=1e-6)
    assert not np.allclose(calm, pushed, atol=1e-3)
