"""Kick re-planning: the shipped boxes re-prove, are sound under 10⁴ sampled motions (each checked
densely, a few certified on their own), re-planned kicks meet the ball to 0.1 mm, outside requests
are refused without writing anything."""

import numpy as np
import pytest

import safemotion as sm
from safemotion.cli import main
from safemotion.errors import InvalidInput
from safemotion.model.evaluate import Evaluator
from safemotion.plan.problem import Problem
from safemotion.replan.box import BoxCertifier, feasible_box
from safemotion.replan.kick import Atlas, OutsideBoxes, Replanner, default_atlas_path
from safemotion.tasks.kick import kick_task
from safemotion.trajectory.motion import Motion

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def atlas():
    return Atlas.load(default_atlas_path())


@pytest.fixture(scope="module")
def entry(atlas):
    return min(atlas.entries, key=lambda e: abs(e.x_m - 0.01) + abs(e.h_m - 0.03))


@pytest.fixture(scope="module")
def problem(hoap3, atlas, entry):
    return Problem.build(
        hoap3, kick_task(hoap3, entry.x_m, entry.h_m, atlas.support, duration=atlas.duration)
    )


@pytest.fixture(scope="module")
def replanner(hoap3, atlas):
    return Replanner(hoap3, atlas)


def test_shipped_boxes_are_certified_and_reprove(atlas, problem):
    """Every box of the shipped atlas, re-proven from the file (its centre certified again, its slopes
    enclosed again): the kick's constraint rows do not depend on the ball, so one certifier serves all."""
    assert len(atlas.entries) >= 10 and all(e.box.certified for e in atlas.entries)
    certifiers = {}
    for e in atlas.entries:
        box = e.box
        key = tuple(box.indices)
        bc = certifiers.setdefault(key, BoxCertifier(problem.certifier, box.indices))
        cert = bc.certificate(bc.centre_bounds(box.centre), box.lower_offset, box.upper_offset, box.centre)
        assert cert.certified, (e.x_m, e.h_m)
        assert np.all(box.lower_offset + box.upper_offset > 0)


def test_atlas_coverage_map_has_no_hole_and_reproves_from_the_file(atlas, replanner):
    """The stated rectangle (at least the thesis's x ∈ [−1, 5] cm, h ∈ [2, 3.7] cm) is covered, cell by
    0.5 mm cell, by proven boxes: the map is proven again here from the atlas file."""
    from safemotion.replan.coverage import coverage_map
    from safemotion.replan.kick import COVERAGE_RECTANGLE

    (x0, x1), (h0, h1) = COVERAGE_RECTANGLE
    assert x0 <= -0.01 and x1 >= 0.05 and h0 <= 0.02 and h1 >= 0.037
    stored = atlas.coverage
    assert stored is not None and stored.complete
    assert (stored.x[0], stored.x[-1], stored.h[0], stored.h[-1]) == (x0, x1, h0, h1)
    assert np.diff(stored.x).max() <= 5e-4 + 1e-15 and np.diff(stored.h).max() <= 5e-4 + 1e-15
    proven = coverage_map(replanner, (x0, x1), (h0, h1), hint=stored)
    assert proven.complete and proven.bound.max() <= 1e-4
    assert all(atlas.entries[i].box.certified for i in np.unique(proven.box))


def test_cell_bounds_hold_at_points_sampled_inside_the_cells(atlas, replanner):
    """The coverage proof's bound over a cell against the contact error at 300 points of each of 20 cells
    (the corners' solutions blended bilinearly, evaluated in floats)."""
    from safemotion.replan.coverage import CellProver

    cover, prover = atlas.coverage, CellProver(replanner)
    rng = np.random.default_rng(3)
    velocity = np.array([atlas.speed, 0.0, 0.0])
    for i, j in np.argwhere(cover.covered)[rng.choice(int(cover.covered.sum()), 20, replace=False)]:
        entry = atlas.entries[cover.box[i, j]]
        qs = []
        for a, b in ((0, 0), (0, 1), (1, 0), (1, 1)):
            x, err, _, _ = replanner.solve_in(
                entry, replanner.target(cover.x[j + b], cover.h[i + a])[1], velocity
            )
            assert err <= replanner.position_tolerance
            qs.append(replanner.joint_angles(x))
        q0, q1, q2, q3 = qs
        bound = prover.bounds(
            np.array([qs]), np.array([[cover.x[j], cover.x[j + 1], cover.h[i], cover.h[i + 1]]])
        )[0]
        assert bound <= 1e-4
        for w0, w1 in rng.uniform(0, 1, (300, 2)):
            q = q0 + w0 * (q1 - q0) + w1 * (q2 - q0) + w0 * w1 * (q3 - q2 - q1 + q0)
            x = cover.x[j] + w0 * (cover.x[j + 1] - cover.x[j])
            h = cover.h[i] + w1 * (cover.h[i + 1] - cover.h[i])
            point = np.asarray(replanner.contact_position(q)).ravel()
            assert np.linalg.norm(point - replanner.target(x, h)[1]) <= bound


def test_every_grid_point_and_1000_random_balls_replan_fast_in_a_certified_box(hoap3, atlas, replanner):
    """Every corner of the 0.5 mm grid and 10³ random ball positions of the rectangle: re-planned inside a
    box (no full plan), contact point within 0.1 mm of the target by Pinocchio's forward kinematics."""
    from reference import sole_points
    from safemotion.replan.kick import COVERAGE_RECTANGLE

    (x0, x1), (h0, h1) = COVERAGE_RECTANGLE
    cover = atlas.coverage
    gx, gh = np.meshgrid(cover.x, cover.h)
    rng = np.random.default_rng(5)
    balls = np.concatenate(
        [
            np.stack([gx.ravel(), gh.ravel()], 1),
            np.stack([rng.uniform(x0, x1, 1000), rng.uniform(h0, h1, 1000)], 1),
        ]
    )
    qs, targets = [], []
    for x, h in balls:
        r = replanner.solve(float(x), float(h))
        assert r.entry.box.certified and r.entry.box.contains(r.x)
        qs.append(replanner.joint_angles(r.x))
        targets.append(replanner.target(float(x), float(h))[1])
    contact = replanner.target(0.01, 0.03)[0]
    points = sole_points(hoap3, atlas.support, np.array(qs), contact)
    assert np.linalg.norm(points - np.array(targets), axis=1).max() <= 1e-4


def test_box_is_sound_for_10k_sampled_motions(entry, problem):
    box = entry.box
    rng = np.random.default_rng(7)
    samples = box.sample(rng, 10_000)
    samples[:64, box.indices] = np.where(
        rng.random((64, box.indices.size)) < 0.5, box.lower[box.indices], box.upper[box.indices]
    )  # corners too
    tau = np.linspace(0, 1, 97)
    worst = max(float(np.max(problem.continuous(x, tau, False)[0] / problem.scales)) for x in samples)
    assert worst <= 0
    for x in samples[[0, 1, 5000]]:  # a corner, and two interior points, certified on their own
        assert problem.certifier.certify(problem.motion(x)).certified


def test_recomputed_box_is_certified_and_contains_samples_that_certify(entry, problem):
    before, after = feasible_box(problem.certifier, entry.box.centre, entry.box.indices, entry.box.names)
    assert before.certified and after.certified
    assert np.all(after.lower_offset >= before.lower_offset) and np.all(
        after.upper_offset >= before.upper_offset
    )
    assert problem.certifier.certify(problem.motion(after.upper)).certified


def test_replanned_kicks_meet_the_ball_and_are_certified(hoap3, replanner, entry, problem):
    ev = Evaluator.build(hoap3, "right")
    for dx, dh in ((0.0015, 0.0), (-0.001, 0.0003), (0.0, -0.0005)):
        x, h = entry.x_m + dx, entry.h_m + dh
        result = replanner.solve(x, h)
        assert result.entry.box.contains(result.x)
        motion = replanner.motion(result, x, h)
        values = ev.at_times(motion, np.array([motion.duration / 2]))
        rot = values["swing_rotation"].reshape(3, 3)
        point = values["swing_position"][0] + rot @ np.array(
            motion.task["impact"]["contact_point_swing_sole_m"]
        )
        assert np.linalg.norm(point - motion.task["impact"]["target_support_sole_m"]) <= 1e-4
        assert problem.certifier.certify(problem.motion(result.x)).certified


def test_outside_request_is_refused_fast_only_and_an_impossible_one_always(replanner, tmp_path, capsys):
    with pytest.raises(OutsideBoxes, match="outside every box"):
        replanner.solve(0.2, 0.03)
    out = tmp_path / "far"
    assert main(["kick", "replan", "--x-cm", "20", "--h-cm", "3", "--fast-only", "-o", str(out)]) == 3
    assert "outside every box" in capsys.readouterr().err
    assert not out.exists()
    # 60 cm ahead is beyond the leg's reach: the full re-optimisation proves it infeasible
    assert main(["kick", "replan", "--x-cm", "60", "--h-cm", "3", "-o", str(out)]) == 3
    assert "infeasible" in capsys.readouterr().err.lower()
    assert not out.exists()


@pytest.mark.slow
def test_a_ball_outside_every_box_gets_a_certified_kick_by_full_replanning(
    hoap3, replanner, tmp_path, capsys
):
    import safemotion as sm

    with pytest.raises(OutsideBoxes):
        replanner.solve(0.07, 0.03)  # 2 cm beyond the covered rectangle, reachable by a full plan
    out = tmp_path / "fallback"
    assert main(["kick", "replan", "--x-cm", "7", "--h-cm", "3", "-o", str(out)]) == 0
    assert "full re-plan" in capsys.readouterr().out
    motion = sm.Motion.load(out / "motion.json").for_robot(hoap3)
    assert motion.certified and sm.certify(hoap3, motion).certified  # re-proven from the file
    imp = motion.task["impact"]
    v = sm.evaluate(hoap3, motion, [imp["tau"] * motion.duration])
    point = v["swing_position"][0] + v["swing_rotation"][0].reshape(3, 3) @ np.array(
        imp["contact_point_swing_sole_m"]
    )
    assert np.linalg.norm(point - imp["target_support_sole_m"]) <= 1e-4


def test_replan_cli_writes_a_certified_motion(tmp_path, entry, capsys):
    out = tmp_path / "rp"
    assert (
        main(
            [
                "kick",
                "replan",
                "--x-cm",
                str(entry.x_m * 100 + 0.1),
                "--h-cm",
                str(entry.h_m * 100),
                "-o",
                str(out),
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "ms" in text and (out / "motion.json").exists() and (out / "replan.png").exists()


def test_box_envelope_holds_every_sampled_motion(hoap3, entry, problem):
    from safemotion.report.kick import box_envelope

    box = entry.box
    contact = np.array(problem.task.impact["contact_point_swing_sole_m"])
    cover, lo, hi = box_envelope(hoap3, box, "right", contact)
    ev = Evaluator.build(hoap3, "right")
    rng = np.random.default_rng(11)
    t = np.linspace(0, box.centre[-1], 997)
    k = np.clip(np.searchsorted(cover, t, side="right") - 1, 0, cover.size - 2)
    for x in box.sample(rng, 40):
        v = ev.at_times(problem.motion(x), t)
        point = v["swing_position"] + v["swing_rotation"].reshape(-1, 3, 3) @ contact
        q = np.stack([point[:, 0], point[:, 2], v["zmp"][:, 0], v["zmp"][:, 1]])
        assert np.all(q >= lo[:, k] - 1e-12) and np.all(q <= hi[:, k] + 1e-12)


def test_kick_plan_rejects_a_bad_duration(tmp_path, capsys):
    out = tmp_path / "neg"
    with pytest.raises(SystemExit) as exc:  # a bad flag: a usage error at parse time
        main(["kick", "plan", "--duration-s", "-1", "-o", str(out)])
    assert (
        exc.value.code == 2 and "--duration-s: expected a finite number in (0, 60]" in capsys.readouterr().err
    )
    assert not out.exists()
    with pytest.raises(InvalidInput, match="kick duration must be a positive number"):
        kick_task(sm.load_robot("hoap3"), 0.01, 0.03, duration=-1.0)


@pytest.mark.slow
def test_atlas_builds_in_parallel_resumes_and_matches_the_shipped_boxes(hoap3, atlas, tmp_path):
    from safemotion.library.atlas import build_atlas_parallel

    shipped = {(round(e.x_m, 5), round(e.h_m, 5)): e for e in atlas.entries}
    positions = [(0.006, 0.03), (0.022, 0.03)]  # two of the shipped lattice's centres
    seen = []
    built, failed = build_atlas_parallel(hoap3, tmp_path, positions, workers=2, progress=seen.append)
    assert not failed and len(built.entries) == 2 and [e["done"] for e in seen] == [1, 2]
    for e in built.entries:
        ref = shipped[(round(e.x_m, 5), round(e.h_m, 5))]
        assert e.box.certified
        # the same box as the shipped atlas's (same code, the optimiser's tolerance apart)
        assert np.allclose(e.box.centre, ref.box.centre, atol=1e-6)
        assert np.allclose(e.box.lower_offset, ref.box.lower_offset, atol=1e-4)
    files = sorted((tmp_path / "boxes").iterdir())
    stamps = [f.stat().st_mtime_ns for f in files]
    again, _ = build_atlas_parallel(hoap3, tmp_path, positions, workers=2, progress=seen.append)
    assert len(seen) == 2 and [f.stat().st_mtime_ns for f in files] == stamps  # nothing redone
    assert Atlas.load(tmp_path / "kick_atlas.json").entries[0].box.certified


@pytest.mark.slow
def test_grow_atlas_makes_the_next_request_fast(tmp_path, capsys):
    grown = tmp_path / "mine.json"
    out = tmp_path / "full"
    assert (
        main(
            [
                "kick",
                "replan",
                "--x-cm",
                "7",
                "--h-cm",
                "3",
                "--grow-atlas",
                str(grown),
                "--no-report",
                "-o",
                str(out),
            ]
        )
        == 0
    )
    assert "atlas grown" in capsys.readouterr().out
    fast = tmp_path / "fast"
    assert (
        main(
            [
                "kick",
                "replan",
                "--x-cm",
                "7.05",
                "--h-cm",
                "3",
                "--atlas",
                str(grown),
                "--fast-only",
                "--no-report",
                "-o",
                str(fast),
            ]
        )
        == 0
    )
    motion = Motion.load(fast / "motion.json")
    assert motion.certified and "inside a proven box" in motion.solver["method"]
