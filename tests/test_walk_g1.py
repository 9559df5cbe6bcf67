"""The Unitree G1 walks (issue 27): footsteps among obstacles and after a moving target on its shipped step
library (scenes `examples/scene_*_g1.json`, HOAP-3's × the leg ratio), each whole walk replayed in MuJoCo as
one run with the G1's own model: landings measured against their planned world pose."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import safemotion as sm
from safemotion.library.store import Library
from safemotion.navigate.follow import follow
from safemotion.navigate.footsteps import StepSet, astar, compose
from safemotion.navigate.scene import load_scene
from safemotion.navigate.walk import walk_dict, walk_motions
from safemotion.robot.registry import bundled
from safemotion.simulate.replay import Replay


@pytest.fixture(scope="module")
def g1_steps():
    robot = sm.load_robot("g1")
    return robot, StepSet(robot, Library.load(bundled("g1").step_library, robot))


def replayed(robot, steps, scene, plan):
    motions, origin = walk_motions(json.loads(json.dumps(walk_dict(steps, scene, plan))))
    return Replay(robot).run(motions), origin


@pytest.mark.slow
def test_g1_walks_among_obstacles_in_physics(g1_steps):
    """14 steps round two obstacles, one MuJoCo run (measured: slip ≤ 0.42 mm loaded, landings ≤ 3.3 mm and
    0.12° from their world plan, demand ≤ 0.91 × the limits): no fall, slip ≤ 1 mm while loaded, landings
    ≤ 1 cm and 3°, demand ≤ 1.0, the last foot within the goal's tolerance."""
    robot, steps = g1_steps
    scene = load_scene("examples/scene_obstacles_g1.json")
    plan = astar(steps, scene)
    assert len(plan.moves) >= 10
    sim, origin = replayed(robot, steps, scene, plan)
    assert not sim.fell and len(sim.landings) == len(plan.moves)
    assert sim.loaded_slip_max_mm <= 1.0 and sim.torque_ratio_max <= 1.0
    assert max(x["error_mm"] for x in sim.landings) <= 10.0
    assert max(x["yaw_error_deg"] for x in sim.landings) <= 3.0
    last = plan.moves[-1].landed
    end = compose(origin, np.r_[sim.series[f"xy_{last}"][-1], sim.series[f"yaw_{last}"][-1]])
    planned = np.asarray(plan.poses[-1], float)
    assert math.hypot(planned[0] - scene.goal[0], planned[1] - scene.goal[1]) <= scene.tolerance_m
    assert math.hypot(end[0] - planned[0], end[1] - planned[1]) <= 0.01


@pytest.mark.slow
def test_g1_follows_a_moving_target_in_physics(g1_steps):
    """The moving target (its times × √leg), followed step by step (13), the walk replayed as one run
    (measured: slip ≤ 0.82 mm loaded, landings ≤ 2.8 mm and 0.21°, demand ≤ 0.91): the bounds above."""
    robot, steps = g1_steps
    scene = load_scene("examples/scene_follow_g1.json")
    run = follow(steps, scene)
    assert run.reached
    sim, origin = replayed(robot, steps, scene, run.plan)
    assert not sim.fell and len(sim.landings) == len(run.plan.moves)
    assert sim.loaded_slip_max_mm <= 1.0 and sim.torque_ratio_max <= 1.0
    assert max(x["error_mm"] for x in sim.landings) <= 10.0
    assert max(x["yaw_error_deg"] for x in sim.landings) <= 3.0
    ends = [
        compose(origin, np.r_[sim.series[f"xy_{f}"][-1], sim.series[f"yaw_{f}"][-1]])
        for f in ("right", "left")
    ]
    assert min(math.hypot(*(e[:2] - run.targets[-1])) for e in ends) <= scene.tolerance_m
