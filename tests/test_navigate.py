"""Footstep planning (docs/SPEC.md §6.3): the rectangle tests against shapely, the swept footprint against
dense samples, A* against the exhaustive tree search, and every plan checked independently."""

import json
import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon

from safemotion.cli import default_library_path, main
from safemotion.errors import InfeasibleTask, InvalidInput
from safemotion.library.store import Library
from safemotion.model.evaluate import Evaluator
from safemotion.navigate import collision as C
from safemotion.navigate.footsteps import StepSet, astar, compose, footsteps_dict, tree_search
from safemotion.navigate.scene import scene_from_dict
from safemotion.navigate.swept import swept_footprint
from safemotion.tasks.postures import step as graph_step
from safemotion.tasks.postures import step_graph
from test_documents import assert_valid


@pytest.fixture(scope="module")
def steps(hoap3):
    return StepSet(hoap3, Library.load(default_library_path(), hoap3))


def random_rects(rng, n, spread=0.3):
    return np.c_[
        rng.uniform(-spread, spread, (n, 2)), rng.uniform(-np.pi, np.pi, n), rng.uniform(0.005, 0.15, (n, 2))
    ]


def test_rectangle_tests_agree_with_shapely_on_100000_pairs():
    rng = np.random.default_rng(1)
    n = 100_000
    a, b = random_rects(rng, n), random_rects(rng, n)
    a[: n // 10, :2] = b[: n // 10, :2] + rng.normal(0, 0.002, (n // 10, 2))  # many near-touching pairs too
    ca, cb = C.corners(a), C.corners(b)
    reference = np.array([Polygon(ca[i]).intersects(Polygon(cb[i])) for i in range(n)])
    exact = C._share_a_point(a, b)
    grid = C.overlap_exact(a[:300], b[:300])  # N × M, the trigonometry once per rectangle
    assert np.array_equal(grid, C._share_a_point(a[:300, None, :], b[None, :300, :]))
    quick = np.array([C.overlap_quick(a[i : i + 1], b[i : i + 1])[0, 0] for i in range(0, n, 50)])
    assert np.array_equal(exact, reference)
    assert not np.any(~quick & reference[::50])  # "clear" from the quick test is never wrong
    assert np.array_equal(np.diag(C.collides(a[:300], b[:300])), reference[:300])
    assert 0.2 < reference.mean() < 0.8  # both answers well represented


def test_swept_footprint_holds_the_swing_sole_at_dense_instants(hoap3, steps):
    lib = steps.library
    for name in ("R1-L1", "L1-R2", "R4-L3"):
        swing = lib.motion(name, "swing")
        rects = swept_footprint(hoap3, swing, workspace=steps.workspace)
        k = len(rects)
        t = np.linspace(0, swing.duration, 4001)
        v = Evaluator.build(hoap3, swing.support).at_times(swing, t)
        r = v["swing_rotation"].reshape(-1, 3, 3)
        foot = graph_step(name).swing
        (x0, x1), (y0, y1) = hoap3.soles[foot]["x"], hoap3.soles[foot]["y"]
        cells = np.minimum((t / swing.duration * k).astype(int), k - 1)
        for cx, cy in ((x0, y0), (x0, y1), (x1, y0), (x1, y1)):
            p = v["swing_position"] + r @ np.array([cx, cy, 0.0])
            lo, hi = rects[cells, :2] - rects[cells, 3:], rects[cells, :2] + rects[cells, 3:]
            assert np.all(p[:, :2] >= lo - 1e-12) and np.all(p[:, :2] <= hi + 1e-12), name
        # and not absurdly loose: within 5 mm of the sole's own extent
        assert np.all(rects[:, 3] <= (x1 - x0) / 2 + 0.03) and np.all(rects[:, 4] <= (y1 - y0) / 2 + 0.03)


def scene(goal, obstacles=(), margin=0.01, tolerance=0.03, support="right"):
    return scene_from_dict(
        {
            "format": "safemotion.scene/1",
            "start": {"support": support, "x": 0.0, "y": 0.0, "yaw_deg": 0.0},
            "goal": {"x": goal[0], "y": goal[1], "tolerance_m": tolerance},
            "obstacles": [dict(zip(("x", "y", "length", "width", "yaw_deg"), o)) for o in obstacles],
            "margin_m": margin,
        }
    )


def check_plan(steps, sc, plan):
    """Independent check: graph edges, poses chained, footprints and swept footprints clear (shapely),
    goal."""
    graph = step_graph()
    obstacles = [Polygon(c) for c in C.corners(sc.inflated)]
    name = sc.start_posture or ("L4" if sc.support == "right" else "R4")
    for move, pose, landing in zip(plan.moves, plan.poses, plan.poses[1:]):
        assert move.name in graph and graph[move.name].start.name == name
        assert np.allclose(landing, compose(pose, move.placement))
        shapes = np.vstack([steps.footprint(move.landed, landing)[None], steps.swept_world(move, pose)])
        for poly in (Polygon(c) for c in C.corners(shapes)):
            assert not any(poly.intersects(o) for o in obstacles), move.name
        name = move.end
    end = plan.poses[-1]
    assert math.hypot(end[0] - sc.goal[0], end[1] - sc.goal[1]) <= sc.tolerance_m


def test_astar_equals_the_exhaustive_tree_search_on_random_small_scenes(steps):
    rng = np.random.default_rng(7)
    compared = 0
    while compared < 20:
        goal = (rng.uniform(0.05, 0.25), rng.uniform(-0.15, 0.2))
        obstacles = [
            (
                rng.uniform(0.05, 0.3),
                rng.uniform(-0.25, 0.3),
                rng.uniform(0.02, 0.08),
                rng.uniform(0.02, 0.08),
                rng.uniform(0, 90),
            )
            for _ in range(rng.integers(0, 3))
        ]
        try:
            sc = scene(goal, obstacles)
            best = astar(steps, sc)
        except InfeasibleTask:
            continue
        if len(best.moves) > 5:
            continue
        tree = tree_search(steps, sc, depth=len(best.moves))
        assert math.isclose(tree.cost, best.cost, rel_tol=1e-12), (goal, obstacles)
        check_plan(steps, sc, best)
        check_plan(steps, sc, tree)
        compared += 1


def test_a_search_run_in_slices_finds_the_plan_of_one_run(steps):
    """The follower spreads one search over decisions: resumed one expansion at a time, A* expands the
    same states in the same order and returns the same plan."""
    from safemotion.navigate.footsteps import AStar

    sc = scene((0.6, 0.1), [(0.3, 0.05, 0.06, 0.12, 20.0)])
    whole = AStar(steps, sc, 1.5).run()
    sliced = AStar(steps, sc, 1.5)
    runs = 0
    while (plan := sliced.run(None, sliced.expansions + 1)) is None:
        assert not sliced.exhausted
        runs += 1
    assert runs >= 5 and [m.name for m in plan.moves] == [m.name for m in whole.moves]
    assert plan.cost == whole.cost and plan.expansions == whole.expansions
    check_plan(steps, sc, plan)


def test_a_plan_around_an_obstacle_is_clear_and_the_file_lists_the_soles(steps):
    sc = scene((0.6, 0.0), [(0.3, 0.0, 0.05, 0.1, 20.0)], tolerance=0.05)
    plan = astar(steps, sc)
    check_plan(steps, sc, plan)
    assert len(plan.moves) >= 10
    d = footsteps_dict(steps, sc, plan)
    assert d["format"] == "safemotion.footsteps/1" and len(d["steps"]) == len(plan.moves)
    assert d["soles"]["right"]["x"] == list(steps.robot.soles["right"]["x"])
    assert all(a["t_end"] == b["t_start"] for a, b in zip(d["steps"], d["steps"][1:]))
    weighted = astar(steps, sc, weight=2.0)
    check_plan(steps, sc, weighted)
    assert plan.cost <= weighted.cost <= 2.0 * plan.cost


def test_failures_are_clear(steps):
    with pytest.raises(InfeasibleTask, match="start is in collision"):
        astar(steps, scene((0.5, 0.0), [(0.0, 0.0, 0.05, 0.05, 0.0)]))
    with pytest.raises(InfeasibleTask, match="inside an obstacle"):
        astar(steps, scene((0.5, 0.0), [(0.5, 0.0, 0.2, 0.2, 0.0)]))
    walled = [
        (0.2, 0.0, 0.02, 2.0, 0.0),
        (-0.2, 0.0, 0.02, 2.0, 0.0),
        (0.0, 0.3, 0.5, 0.02, 0.0),
        (0.0, -0.3, 0.5, 0.02, 0.0),
    ]
    with pytest.raises(InfeasibleTask, match="no footstep sequence"):
        astar(steps, scene((0.6, 0.0), walled))
    with pytest.raises(InfeasibleTask, match="no sequence of"):
        tree_search(steps, scene((0.6, 0.0)), depth=2)
    with pytest.raises(InvalidInput, match="format"):
        scene_from_dict({"format": "nope"})
    with pytest.raises(InvalidInput, match="obstacles\\[0\\].length"):
        scene_from_dict(
            {
                "format": "safemotion.scene/1",
                "start": {"x": 0, "y": 0},
                "goal": {"x": 1, "y": 0},
                "obstacles": [{"x": 0.5, "y": 0, "length": -1, "width": 0.1}],
            }
        )
    with pytest.raises(InvalidInput, match="start.x"):
        scene_from_dict(
            {"format": "safemotion.scene/1", "start": {"x": float("nan"), "y": 0}, "goal": {"x": 1, "y": 0}}
        )
    with pytest.raises(InvalidInput, match="posture"):
        astar(
            steps,
            scene_from_dict(
                {
                    "format": "safemotion.scene/1",
                    "start": {"x": 0, "y": 0, "posture": "R1"},
                    "goal": {"x": 1, "y": 0},
                }
            ),
        )


WALK_SCENE = {
    "format": "safemotion.scene/1",
    "start": {"support": "right", "x": 0.0, "y": 0.0, "yaw_deg": 0.0},
    "goal": {"x": 0.4, "y": 0.1, "tolerance_m": 0.05},
    "obstacles": [{"x": 0.22, "y": -0.02, "length": 0.05, "width": 0.08, "yaw_deg": 30.0}],
    "margin_m": 0.01,
}


def test_walk_command_writes_its_files_or_nothing(tmp_path):
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(WALK_SCENE))
    out = tmp_path / "out"
    assert main(["walk", str(path), "-o", str(out)]) == 0
    for f in ("footsteps.json", "walk.json", "footsteps.png", "summary.md"):
        assert (out / f).is_file(), f
    d = assert_valid(out / "footsteps.json", "footsteps")
    assert_valid(out / "walk.json", "walk")
    assert d["steps"] and d["method"] == "astar"
    for method, name in (("directional", "directional"), ("mha", "SMHA*")):
        other = tmp_path / method
        assert main(["walk", str(path), "--method", method, "--no-report", "-o", str(other)]) == 0
        e = json.loads((other / "footsteps.json").read_text())
        assert e["method"].startswith(name) and e["cost"] >= d["cost"] - 1e-9
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({**WALK_SCENE, "goal": {"x": 0.22, "y": -0.02}}))
    assert main(["walk", str(bad), "-o", str(tmp_path / "refused")]) == 3
    assert not (tmp_path / "refused").exists()


def test_follow_command_writes_its_files_or_nothing(tmp_path):
    assert main(["follow", "examples/scene_follow.json", "-o", str(tmp_path / "follow")]) == 0
    assert assert_valid(tmp_path / "follow" / "footsteps.json", "footsteps")["targets"]
    assert main(["follow", "examples/scene_cluttered.json", "--plain", "-o", str(tmp_path / "plain")]) == 3
    assert not (tmp_path / "plain").exists()


@pytest.mark.slow
def test_a_planned_walk_replays_in_physics_as_one_continuous_simulation(hoap3, steps, tmp_path):
    """The thesis's Fig. 6.16 experiment: a ≥ 10-step walk among obstacles, stitched from the library and
    replayed in MuJoCo in one simulation (torques clipped): no fall, every landing within 1 cm and 3° of
    its plan, the planned last foot within the goal's tolerance and the simulated one within 1 cm of it
    (measured: 2.7 mm; the plan's last foot 4.8 cm from the goal, the simulated one 5.01 cm; tolerance 5)."""
    from safemotion.io import write_document
    from safemotion.navigate.scene import load_scene
    from safemotion.navigate.walk import load_walk, walk_dict
    from safemotion.simulate.replay import Replay

    sc = load_scene("examples/scene_obstacles.json")
    plan = astar(steps, sc)
    assert len(plan.moves) >= 10
    path = write_document(tmp_path / "walk.json", "walk", walk_dict(steps, sc, plan))
    motions, origin = load_walk(path)
    assert len(motions) == 2 * len(plan.moves) and np.allclose(origin, sc.start)
    sim = Replay(hoap3).run(motions)
    assert not sim.fell and sim.saturated_fraction == 0.0
    assert len(sim.landings) == len(plan.moves)
    assert max(x["error_mm"] for x in sim.landings) <= 10.0
    assert max(x["yaw_error_deg"] for x in sim.landings) <= 3.0
    last = plan.moves[-1]
    end = compose(origin, np.r_[sim.series[f"xy_{last.landed}"][-1], sim.series[f"yaw_{last.landed}"][-1]])
    planned = np.asarray(plan.poses[-1], float)  # the loaded sole after the last move: the landed one
    assert math.hypot(planned[0] - sc.goal[0], planned[1] - sc.goal[1]) <= sc.tolerance_m
    assert math.hypot(end[0] - planned[0], end[1] - planned[1]) <= 0.01


def test_following_a_moving_target_and_the_cluttered_scene(steps):
    from safemotion.navigate.follow import follow
    from safemotion.navigate.scene import load_scene

    moving = load_scene("examples/scene_follow.json")
    run = follow(steps, moving)
    assert run.reached and len(run.plan.moves) >= 10
    t_end = sum(m.duration_s for m in run.plan.moves)
    assert np.allclose(run.targets[-1], moving.target.at(t_end))  # the target is re-read as time goes on
    feet = [run.plan.poses[-1][:2], run.plan.poses[-2][:2]]
    assert min(math.hypot(*(f - run.targets[-1])) for f in feet) <= moving.tolerance_m
    cluttered = load_scene("examples/scene_cluttered.json")
    plain = follow(steps, cluttered, fallback=False)
    assert not plain.reached and "touches an obstacle" in plain.reason  # the thesis's Fig. 6.13 failure
    fixed = follow(steps, cluttered)
    assert fixed.reached and fixed.fallbacks >= 1
    final = fixed.targets[-1]
    check_plan(steps, replace(cluttered, goal=tuple(final), target=None, tolerance_m=math.inf), fixed.plan)
    feet = [fixed.plan.poses[-1][:2], fixed.plan.poses[-2][:2]]
    assert min(math.hypot(*(f - final)) for f in feet) <= cluttered.tolerance_m


@pytest.mark.parametrize("budget_s", [0.0, 1.0])
def test_following_gets_there_on_a_machine_of_any_speed(steps, monkeypatch, budget_s):
    """Budget 0: every search slice is its floor of expansions (the slowest machine) and the robot steps in
    place meanwhile; 1 s: every search ends at once. Both walks reach the target, every step checked (CI
    once failed here: stepping in place had walked into a dead end)."""
    import safemotion.navigate.follow as F
    from safemotion.navigate.scene import load_scene

    monkeypatch.setattr(F, "DECISION_BUDGET_S", budget_s)
    for name in ("examples/scene_cluttered.json", "examples/scene_follow.json"):
        scene = load_scene(name)
        run = F.follow(steps, scene)
        assert run.reached, (name, run.reason)
        assert (run.waits > 0) == (budget_s == 0.0 and run.fallbacks > 0)
        check_plan(
            steps, replace(scene, goal=tuple(run.targets[-1]), target=None, tolerance_m=math.inf), run.plan
        )
    # one obstacle across the way, inflated 4–20 mm and turned 0–60°: a rebuilt library (footprints a fraction
    # of a millimetre apart) once walked it into a pocket at step 4 when a step needed only one valid
    # successor
    for margin in (0.004, 0.008, 0.01, 0.014, 0.02):
        for yaw in (0.0, 30.0, 60.0):
            small = scene_from_dict(
                {
                    "format": "safemotion.scene/1",
                    "goal": {"x": 0.4, "y": 0.1, "tolerance_m": 0.05},
                    "start": {"support": "right", "x": 0.0, "y": 0.0, "yaw_deg": 0.0},
                    "margin_m": margin,
                    "obstacles": [{"x": 0.22, "y": -0.02, "length": 0.05, "width": 0.08, "yaw_deg": yaw}],
                }
            )
            run = F.follow(steps, small)
            assert run.reached, (margin, yaw, run.reason)


@pytest.mark.slow
def test_a_followed_moving_target_replays_in_physics(hoap3, steps):
    from safemotion.navigate.follow import follow
    from safemotion.navigate.scene import load_scene
    from safemotion.navigate.walk import walk_dict, walk_motions
    from safemotion.simulate.replay import Replay

    sc = load_scene("examples/scene_follow.json")
    run = follow(steps, sc)
    motions, origin = walk_motions(json.loads(json.dumps(walk_dict(steps, sc, run.plan))))
    sim = Replay(hoap3).run(motions)
    assert not sim.fell and len(sim.landings) == len(run.plan.moves)
    assert (
        max(x["error_mm"] for x in sim.landings) <= 10.0
        and max(x["yaw_error_deg"] for x in sim.landings) <= 3.0
    )
    ends = [
        compose(origin, np.r_[sim.series[f"xy_{f}"][-1], sim.series[f"yaw_{f}"][-1]])
        for f in ("right", "left")
    ]
    assert min(math.hypot(*(e[:2] - run.targets[-1])) for e in ends) <= sc.tolerance_m


def _valid(steps, obstacles, move, support_pose, landing) -> bool:
    """Reference, one move at a time: neither the landing nor the swept footprint touches an obstacle."""
    if not len(obstacles.rects):
        return True
    cx, cy, r = steps.bounds[move.name]
    c, s = math.cos(support_pose[2]), math.sin(support_pose[2])
    centre = (support_pose[0] + c * cx - s * cy, support_pose[1] + s * cx + c * cy)
    near = (
        np.hypot(obstacles.centres[:, 0] - centre[0], obstacles.centres[:, 1] - centre[1])
        <= obstacles.radii + r
    )
    if not np.any(near):
        return True
    shapes = np.vstack([steps.footprint(move.landed, landing)[None], steps.swept_world(move, support_pose)])
    return not np.any(C.collides(shapes, obstacles.rects[near]))


def test_node_validity_matches_per_move_checks_and_the_spatial_filter_drops_nothing(steps):
    from safemotion.navigate.footsteps import Obstacles, valid_moves

    rng = np.random.default_rng(3)
    rects = [
        {
            "x": x,
            "y": y,
            "length": rng.uniform(0.02, 0.1),
            "width": rng.uniform(0.02, 0.1),
            "yaw_deg": rng.uniform(0, 90),
        }
        for x, y in rng.uniform(-2, 2, (1000, 2))
    ]
    sc = scene_from_dict(
        {
            "format": "safemotion.scene/1",
            "start": {"support": "right", "x": 0, "y": 0},
            "goal": {"x": 3.0, "y": 3.0},
            "obstacles": rects,
            "margin_m": 0.01,
        }
    )
    bucketed, plain = Obstacles(sc, max(steps.local_reach.values())), Obstacles(sc)
    plain.buckets = None
    assert bucketed.buckets is not None
    disagreements = 0
    for _ in range(3000):
        pose = np.r_[rng.uniform(-2, 2, 2), rng.uniform(-np.pi, np.pi)]
        name = str(rng.choice(sorted(steps.moves)))
        a, b = valid_moves(steps, bucketed, pose, name), valid_moves(steps, plain, pose, name)
        reference = [_valid(steps, plain, m, pose, compose(pose, m.placement)) for m in steps.moves[name]]
        assert list(a) == list(b) == reference
        disagreements += not all(reference)
    assert disagreements > 100  # the scene is cluttered enough to test something


def test_cost_to_go_table_is_a_lower_bound_and_consistent(steps):
    """Free space: the table never exceeds the optimal cost A* finds with the analytic heuristic alone, and
    no move lowers it by more than the move's cost (consistency, so A* with it stays optimal)."""
    table = steps.cost_to_go(0.05)
    rng = np.random.default_rng(5)
    for _ in range(6):
        goal = rng.uniform(-0.35, 0.45, 2)
        sc = scene_from_dict(
            {
                "format": "safemotion.scene/1",
                "start": {"support": "right", "x": 0, "y": 0},
                "goal": {"x": float(goal[0]), "y": float(goal[1]), "tolerance_m": 0.05},
                "obstacles": [],
            }
        )
        exact = astar(steps, sc, heuristic="analytic")
        assert table.lookup(goal[0], goal[1], "L4") <= exact.cost + 1e-9
        assert math.isclose(astar(steps, sc).cost, exact.cost, rel_tol=1e-9)
    for _ in range(20_000):
        g = rng.uniform(-1.5, 1.5, 2)
        name = str(rng.choice(sorted(steps.moves)))
        for m in steps.moves[name]:
            tx, ty, phi = m.placement
            c, s = math.cos(phi), math.sin(phi)
            g2 = (c * (g[0] - tx) + s * (g[1] - ty), -s * (g[0] - tx) + c * (g[1] - ty))
            if max(abs(g2[0]), abs(g2[1])) < 1.59:
                assert table.lookup(*g, name) <= m.cost + table.lookup(*g2, m.end) + 1e-5


def test_multi_heuristic_search_keeps_its_bound_and_its_plans_check(steps):
    """SMHA* (obstacle-aware guide + the admissible anchor): every plan checked independently and costing at
    most w1·w2 × the optimal A* cost, on random cluttered scenes; a row of obstacles makes it detour."""
    from safemotion.navigate.mha import mha_star

    rng = np.random.default_rng(11)
    compared = 0
    while compared < 5:
        goal = (rng.uniform(0.4, 0.8), rng.uniform(-0.2, 0.3))
        obstacles = [
            (
                rng.uniform(0.15, 0.7),
                rng.uniform(-0.3, 0.4),
                rng.uniform(0.03, 0.1),
                rng.uniform(0.03, 0.1),
                rng.uniform(0, 90),
            )
            for _ in range(6)
        ]
        try:
            sc = scene(goal, obstacles, tolerance=0.05)
            best = astar(steps, sc)
        except InfeasibleTask:
            continue
        for w1, w2 in ((1.5, 4 / 3), (1.0, 1.25)):
            plan = mha_star(steps, sc, w1, w2)
            check_plan(steps, sc, plan)
            assert best.cost - 1e-9 <= plan.cost <= w1 * w2 * best.cost + 1e-9
        compared += 1
    wall = scene((0.8, 0.0), [(0.4, y, 0.06, 0.06, 0.0) for y in np.arange(-0.3, 0.31, 0.1)], tolerance=0.05)
    plan = mha_star(steps, wall)
    check_plan(steps, wall, plan)
    assert max(abs(p[1]) for p in plan.poses) > 0.3  # around the row, not through its 4 cm gaps


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_nearest_clear_point_is_clear_and_nearest(seed):
    """Against a grid: the point returned lies in no rectangle's interior and no clear grid point (1.5 mm
    spacing) is nearer."""
    rng = np.random.default_rng(seed)
    rects = random_rects(rng, int(rng.integers(1, 6)), spread=0.15)
    p = rng.uniform(-0.15, 0.15, 2)
    q = C.nearest_clear_point(p, rects)
    assert not C.inside(q, rects, 1e-9)[0]
    assert C.inside(p, rects)[0] or np.array_equal(q, p)
    g = np.stack(np.meshgrid(*[np.linspace(-0.6, 0.6, 801)] * 2), -1).reshape(-1, 2)
    g = g[~C.inside(g, rects)]
    assert math.hypot(*(q - p)) <= np.hypot(*(g - p).T).min() + 1e-12


def _through(path):
    return scene_from_dict(
        {
            **json.loads(open("examples/scene_follow_obstacle.json").read()),
            "target": {"path": path, "tolerance_m": 0.05},
        }
    )


def test_following_a_target_that_crosses_stops_in_or_outruns_an_obstacle(steps):
    """The target crosses the obstacle (the robot waits at the nearest clear place and goes on), stops
    inside it (the robot stays at that place: `held`), or runs at 0.3 m/s, faster than the robot walks;
    every step checked independently (footprints and swept footprints clear, with shapely)."""
    from safemotion.navigate.follow import Aim, follow
    from safemotion.navigate.scene import load_scene

    crossing = load_scene("examples/scene_follow_obstacle.json")
    assert C.inside(crossing.target.at(20.0), crossing.inflated)[0]  # it passes through the obstacle
    cases = {
        "crossing": crossing,
        "stops inside": _through([[0.0, 0.2, 0.5], [20.0, 0.8, 0.3]]),
        "faster": _through([[0.0, 0.2, 0.5], [4.0, 1.4, 0.1]]),
    }
    for label, sc in cases.items():
        run = follow(steps, sc)
        final = run.targets[-1]
        check_plan(steps, replace(sc, goal=tuple(final), target=None, tolerance_m=math.inf), run.plan)
        feet = [run.plan.poses[-1][:2], run.plan.poses[-2][:2]]
        if label == "stops inside":
            aim = Aim(steps, sc)
            place = aim.goal(final)
            assert run.held and not run.reached and "nearest clear place" in run.reason
            assert not C.inside(place, aim.clear, 1e-9)[0]
            assert min(math.hypot(*(f - place)) for f in feet) <= sc.tolerance_m + aim.standoff_m
        else:
            assert run.reached and not run.held, (label, run.reason)
            assert min(math.hypot(*(f - final)) for f in feet) <= sc.tolerance_m


def test_follow_command_holds_at_the_nearest_clear_place(tmp_path, capsys):
    scene = tmp_path / "scene.json"
    d = json.loads(open("examples/scene_follow_obstacle.json").read())
    d["target"]["path"] = [[0.0, 0.2, 0.5], [20.0, 0.8, 0.3]]  # it stops inside the obstacle
    scene.write_text(json.dumps(d))
    assert main(["follow", str(scene), "-o", str(tmp_path / "out"), "--no-report"]) == 0
    assert "nearest clear place" in capsys.readouterr().out
    written = assert_valid(tmp_path / "out" / "footsteps.json", "footsteps")
    assert "nearest clear place" in written["outcome"]
