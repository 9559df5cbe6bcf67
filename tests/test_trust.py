"""Nothing is called certified that was not proven for exactly that content (issue 25): what verify checks is
the user's, not the file's; a certificate is bound to its content by SHA-256 and every reader recomputes it;
a file whose portable splines are not exactly its parametrisation is refused; fast paths re-prove."""

import copy
import json
import math
import shutil

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import safemotion as sm
from safemotion.certify.binding import bind, required_kinds, status
from safemotion.cli import default_library_path, main
from safemotion.errors import InvalidInput
from safemotion.library.store import Library
from safemotion.trajectory.bspline import JointTrajectory, representable_duration
from safemotion.trajectory.motion import Motion, read_motion, rest_motion
from test_certify import standing


def fast_knee(robot) -> Motion:
    """The left knee flexes 1.2 rad and back in 0.2 s: joint speed and torque far over their limits."""
    c = np.repeat(standing()[:, None], 5, axis=1)
    c[9, 2] = 1.2
    return Motion(robot="hoap3", support="right", joints=robot.leg_joints, trajectory=JointTrajectory(c, 0.2))


@pytest.fixture(scope="module")
def still(hoap3) -> Motion:
    """A certified motion (standing still 1 s) with its certificate bound to it."""
    motion = rest_motion(hoap3, "right", 1.0, posture=standing())
    return bind(hoap3, motion, sm.certify(hoap3, motion, constraints=required_kinds(motion)))


@pytest.mark.parametrize("kinds", [["q"], []])
def test_a_file_cannot_choose_what_verify_checks(hoap3, tmp_path, capsys, kinds):
    motion = fast_knee(hoap3)
    motion = motion.with_(task={"continuous": kinds})
    path = motion.save(tmp_path / "m.json")
    assert main(["verify", str(path)]) == 1
    out = capsys.readouterr().out
    assert "VIOLATED" in out and "CERTIFIED" not in out


def test_a_file_that_drops_its_ground_rows_is_still_held_above_the_floor(hoap3, tmp_path, capsys):
    """A motion whose free sole dips 0.85 mm into the floor, its task listing no ground rows: VIOLATED by the
    "floor" rows every single-support motion gets (CERTIFIED on the other kinds before)."""
    from test_certify import random_motion

    motion = random_motion(hoap3, 0, scale=0.01, duration=1.5)
    path = motion.with_(task={"continuous": ["q", "dq", "tau", "cone", "fz", "collision"]}).save(
        tmp_path / "m.json"
    )
    assert main(["verify", str(path)]) == 1
    out = capsys.readouterr().out
    assert "VIOLATED" in out and "floor[" in out


def test_a_partial_check_is_labelled_partial_never_certified(hoap3, tmp_path, capsys):
    path = fast_knee(hoap3).save(tmp_path / "m.json")
    assert main(["verify", str(path), "--only", "q"]) == 0
    out = capsys.readouterr().out
    assert "PARTIAL" in out and "CERTIFIED" not in out.replace("certified for the kinds asked only", "")
    assert main(["verify", str(path), "--only", "q", "--write"]) == 0
    capsys.readouterr()
    data = json.loads(path.read_text())
    assert data["certified"] is False  # a partial proof never flags the file certified
    assert status(hoap3, data).status == "partial"
    assert main(["verify", str(path), "--only", "nonsense"]) == 3


def test_verify_checks_the_cone_whatever_contact_the_file_names(hoap3, tmp_path, capsys, still):
    data = still.to_dict()
    data["task"] = {
        "continuous": ["q", "dq", "tau", "zmp", "friction", "fz", "collision"],
        "contact": "thesis",
    }
    (tmp_path / "m.json").write_text(json.dumps(data))
    assert main(["verify", str(tmp_path / "m.json")]) == 0
    out = capsys.readouterr().out
    assert "cone" in out and "PARTIAL" not in out
    assert main(["verify", str(tmp_path / "m.json"), "--contact", "thesis"]) == 0
    assert "PARTIAL" in capsys.readouterr().out


def test_undecided_has_its_own_exit_code(hoap3, tmp_path, monkeypatch, still):
    """Undecided (no bound ≤ 0 everywhere, no violation proven) exits 4, not 2 (argparse's usage error)."""
    path = still.save(tmp_path / "m.json")
    real = sm.certify

    def unsettled(*args, **kwargs):
        cert = real(*args, **kwargs)
        cert.upper[0, 0], cert.lower[0, 0] = 1.0, -1.0  # one sign left unsettled
        return cert

    import sys

    monkeypatch.setattr(
        sys.modules["safemotion.certify.verify"], "certify", unsettled
    )  # where verify finds it
    assert main(["verify", str(path)]) == 4


def nullspace_edit(d: dict, joint: int = 9, size: float = 0.1) -> dict:
    """The portable spline of `joint` moved by `size` rad on an interior control point (equal at both ends
    and at every instant where that basis function vanishes): the parametrisation is left as it was."""
    d = copy.deepcopy(d)
    c = d["splines"][joint]["coefficients"]
    c[4] += size
    return d


@pytest.mark.parametrize(
    "edit",
    [
        lambda d: nullspace_edit(d),
        lambda d: nullspace_edit(d, size=1e-12),
        lambda d: {
            **d,
            "splines": [
                {**s, "coefficients": [v * (1 + 5e-6) for v in s["coefficients"]]} for s in d["splines"]
            ],
        },
        lambda d: {
            **d,
            "splines": [{**s, "knots": [v * (1 + 1e-15) for v in s["knots"]]} for s in d["splines"]],
        },
    ],
)
def test_splines_that_are_not_exactly_the_parametrisation_are_refused(hoap3, tmp_path, capsys, still, edit):
    (tmp_path / "m.json").write_text(json.dumps(edit(still.to_dict())))
    assert main(["verify", str(tmp_path / "m.json")]) == 3
    err = capsys.readouterr().err
    assert err.startswith("error:") and "parametrisation" in err, err
    with pytest.raises(InvalidInput):
        Motion.load(tmp_path / "m.json")


def test_written_splines_are_exactly_the_certified_curve(hoap3):
    """Every knot j·T/(Ns+1) is an exact double (T/(Ns+1) kept to 48 bits), so the portable splines, read as
    exact rationals, are the parametrisation's curve: the same polynomial on every piece."""
    from safemotion.trajectory.spline import SplineMotion

    rng = np.random.default_rng(1)
    for T in (0.1689, 1.5, 1 / 3, 2.0e-3, 7.77):
        for ns in (4, 5, 9):
            m = Motion(
                robot="hoap3",
                support="right",
                joints=hoap3.leg_joints,
                trajectory=JointTrajectory(rng.normal(size=(12, ns)), T),
            )
            assert (
                abs(m.duration - T) <= 2**-47 * T and representable_duration(m.duration, ns + 1) == m.duration
            )
            portable = SplineMotion.from_dict(m.to_dict())
            breakpoints, pieces = m.trajectory.exact_pieces()
            assert portable.breakpoints == breakpoints and portable.exact_pieces == pieces
            assert Motion.from_dict(m.to_dict()).trajectory.duration == m.duration


def numeric_leaves(obj, path=()):
    """Paths to every number in a JSON document."""
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from numeric_leaves(v, path + (k,))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from numeric_leaves(v, path + (i,))
    elif isinstance(obj, (int, float)) and not isinstance(obj, bool):
        yield path


def edited(d: dict, path, digit: int) -> dict:
    """`d` with the number at `path` changed in one decimal digit (its last significant one, by ±digit)."""
    d = copy.deepcopy(d)
    node = d
    for k in path[:-1]:
        node = node[k]
    v = node[path[-1]]
    if isinstance(v, int):
        node[path[-1]] = v + digit
    else:
        text = repr(float(v))
        mantissa, _, exponent = text.partition("e")
        last = len(mantissa.rstrip("0")) - 1 if "." in mantissa else len(mantissa) - 1
        while not mantissa[last].isdigit():
            last -= 1
        new = mantissa[:last] + str((int(mantissa[last]) + digit) % 10) + mantissa[last + 1 :]
        node[path[-1]] = float(new + ("e" + exponent if exponent else ""))
        if node[path[-1]] == v:
            node[path[-1]] = math.nextafter(v, math.inf)
    return d


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_editing_one_digit_anywhere_unbinds_the_certificate(hoap3, still, data):
    """A certified, bound motion file: change one digit of any number in it (the solver's log aside) and no
    reader may call it certified — the file is refused, or its certificate no longer matches."""
    d = json.loads(json.dumps(still.to_dict()))
    assert status(hoap3, d).certified
    paths = [p for p in numeric_leaves(d) if p[0] not in ("solver",)]
    path = data.draw(st.sampled_from(paths))
    changed = edited(d, path, data.draw(st.integers(1, 9)))
    try:
        motion = Motion.from_dict(changed)
    except InvalidInput:
        return  # refused: the splines no longer match the parametrisation, or a value is out of range
    assert not status(hoap3, changed, motion).certified, path


def test_report_never_shows_a_stale_embedded_certificate(hoap3, tmp_path, capsys, still):
    stale = still.with_(trajectory=fast_knee(hoap3).trajectory)  # the old certificate, a new motion
    path = stale.save(tmp_path / "m.json")
    assert not status(hoap3, json.loads(path.read_text())).certified
    assert main(["report", str(path), "-o", str(tmp_path / "r")]) == 0
    page = (tmp_path / "r" / "report.html").read_text()
    assert "does not count" in page and "VIOLATED" in page
    capsys.readouterr()


@pytest.fixture(scope="module")
def edited_library(hoap3, tmp_path_factory):
    """A copy of the shipped library with one digit of one swing file changed (R1-L1's certificate)."""
    folder = tmp_path_factory.mktemp("lib") / "library"
    shutil.copytree(default_library_path(), folder)
    index = json.loads((folder / "index.json").read_text())
    rel = index["steps"]["R1-L1"]["swing"]
    data = json.loads((folder / rel).read_text())
    data["parametrisation"]["coefficients"][9][2] += 0.3  # the splines follow: a consistent, unproven file
    data["splines"] = Motion.from_dict({**data, "splines": None}).to_dict()["splines"]
    (folder / rel).write_text(json.dumps(data))
    return folder


def test_an_edited_library_file_is_never_used_as_certified(hoap3, edited_library):
    lib = Library.load(edited_library, hoap3)
    assert not lib.steps["R1-L1"]["certified"] and "R1-L1" in lib.demoted[0]
    assert sum(1 for e in lib.steps.values() if e["certified"]) == len(lib.steps) - 1
    shipped = Library.load(default_library_path(), hoap3)
    assert not shipped.demoted and all(e["certified"] for e in shipped.steps.values())


def test_library_list_and_show_say_an_edited_step_is_not_certified(edited_library, tmp_path, capsys):
    assert main(["library", "list", "--library", str(edited_library)]) == 0
    row = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("| R1-L1 "))
    assert "no:" in row and "SHA-256" in row, row  # the index said yes: its file no longer matches
    assert (
        main(["library", "show", "R1-L1", "--library", str(edited_library), "-o", str(tmp_path / "show")])
        == 0
    )
    assert "NOT certified" in capsys.readouterr().err


def test_a_library_of_another_contact_model_or_weaker_safety_is_refused(hoap3, tmp_path, capsys):
    from safemotion.certify.constraints import DEFAULT_SAFETY, Safety

    folder = tmp_path / "library"
    shutil.copytree(default_library_path(), folder)
    index = json.loads((folder / "index.json").read_text())
    lib = Library.load(folder, hoap3)
    lib.require(DEFAULT_SAFETY)
    with pytest.raises(InvalidInput, match="weaker"):
        lib.require(Safety(tau=0.2, cop_m=0.005))
    index.update(contact="thesis", safety=None)
    (folder / "index.json").write_text(json.dumps(index))
    scene = default_library_path().parent.parent.parent.parent / "examples" / "scene_obstacles.json"
    assert main(["walk", str(scene), "--library", str(folder), "-o", str(tmp_path / "w")]) == 3
    assert "contact model" in capsys.readouterr().err


SHORT_WALK = {
    "format": "safemotion.scene/1",
    "start": {"support": "right", "x": 0.0, "y": 0.0, "yaw_deg": 0.0},
    "goal": {"x": 0.12, "y": 0.0, "tolerance_m": 0.03},
    "obstacles": [],
    "margin_m": 0.01,
}


def test_an_edited_embedded_walk_motion_is_not_certified(hoap3, tmp_path, capsys):
    from safemotion.navigate.walk import walk_standing

    scene = tmp_path / "scene.json"  # two steps straight ahead: the edit is in the second one's swing
    scene.write_text(json.dumps(SHORT_WALK))
    assert main(["walk", str(scene), "-o", str(tmp_path / "w"), "--no-report"]) == 0
    capsys.readouterr()
    walk = json.loads((tmp_path / "w" / "walk.json").read_text())
    assert all(s.certified for _, _, s in walk_standing(hoap3, walk))
    embedded = walk["steps"][1]["swing"]["motion"]
    embedded["parametrisation"]["coefficients"][2][2] += 0.01
    embedded["splines"] = Motion.from_dict({**embedded, "splines": None}).to_dict()["splines"]
    (tmp_path / "w" / "walk.json").write_text(json.dumps(walk))
    standings = walk_standing(hoap3, walk)
    assert [s.certified for _, _, s in standings].count(False) == 1 and not standings[2][2].certified
    assert main(
        ["simulate", str(tmp_path / "w" / "walk.json"), "-o", str(tmp_path / "sim"), "--hold-s", "0.1"]
    ) in (0, 1)
    assert "1 of" in capsys.readouterr().out


def test_a_resumed_build_replans_an_edited_file(hoap3, tmp_path):
    from safemotion.library.build import build_library

    folder = tmp_path / "lib"
    build_library(hoap3, folder, ["R1-L1"], workers=1)
    index = json.loads((folder / "index.json").read_text())
    rel = index["steps"]["R1-L1"]["swing"]
    before = (folder / rel).read_bytes()
    data = json.loads(before)
    data["certificate"]["constraints"][0]["upper"][0] -= 1.0  # a forged bound
    (folder / rel).write_text(json.dumps(data))
    events = []
    lib = build_library(hoap3, folder, ["R1-L1"], workers=1, progress=events.append)
    assert [e["job"] for e in events] == ["swing R1-L1"]  # the edited file re-planned, the transfer kept
    assert lib.steps["R1-L1"]["certified"] and not lib.demoted
    assert status(hoap3, json.loads((folder / rel).read_text())).certified


@pytest.mark.parametrize("edit", ["fixed coefficient", "duration"])
def test_an_edited_atlas_box_is_never_used_and_a_fast_replan_is_proven_again(hoap3, tmp_path, capsys, edit):
    """The serving box's fixed coefficient +0.3 rad, or the atlas's T halved: printed "certified True" and
    wrote a violated motion before. Now the edited box's seal fails and it is never used; whatever is
    written is certified by a proof of its own, which verify confirms."""
    from safemotion.replan.kick import Atlas, Replanner, default_atlas_path

    atlas = Atlas.load(default_atlas_path())
    replanner = Replanner(hoap3, atlas)
    assert not replanner.unbound  # the shipped atlas: every box sealed by the process that proved it
    e = atlas.entries[atlas.coverage.box_for(0.01, 0.03)]
    raw = json.loads(default_atlas_path().read_text())
    k = next(i for i, d in enumerate(raw["entries"]) if d["x_m"] == e.x_m and d["h_m"] == e.h_m)
    if edit == "duration":
        raw["duration_s"] /= 2
        raw["entries"][k]["box"]["centre"][-1] /= 2
    else:
        fixed = next(
            i for i in range(len(e.box.centre) - 1) if i not in set(e.box.indices) and i % 5 not in (0, 4)
        )
        raw["entries"][k]["box"]["centre"][fixed] += 0.3
    (tmp_path / "atlas.json").write_text(json.dumps(raw))
    edited = Replanner(hoap3, Atlas.load(tmp_path / "atlas.json"))
    assert k in edited.unbound
    out = tmp_path / "rp"
    code = main(
        [
            "kick",
            "replan",
            "--x-cm",
            "1",
            "--h-cm",
            "3",
            "--fast-only",
            "--atlas",
            str(tmp_path / "atlas.json"),
            "-o",
            str(out),
            "--no-report",
        ]
    )
    text = capsys.readouterr()
    if code == 0:  # another, intact box served it: its motion is proven again and verify agrees
        assert "CERTIFIED" in text.out
        assert main(["verify", str(out / "motion.json")]) == 0
    else:
        assert code == 3 and "error:" in text.err and not (out / "motion.json").exists()


@pytest.fixture(scope="module")
def dense_rows(hoap3):
    """Per (support, safety): the KINDS rows as a numeric CasADi function of (q, q̇, q̈): the dense check."""
    import casadi as ca

    from safemotion.certify.constraints import KINDS, constraint_expressions

    made = {}

    def rows(support, safety):
        key = (support, repr(safety))
        if key not in made:
            model = sm.Evaluator.build(hoap3, support).model
            g, infos = constraint_expressions(model, model.values(window=model.window_of(0)), KINDS, safety)
            made[key] = ca.Function("g", [model.q, model.dq, model.ddq], [g]), [i.name for i in infos]
        return made[key]

    return rows


@settings(
    max_examples=40,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[
        HealthCheck.function_scoped_fixture,
        HealthCheck.too_slow,
        HealthCheck.nested_given,
    ],
)
@given(data=st.data())
def test_fuzzed_motion_files_get_an_error_or_a_verdict_dense_samples_agree_with(
    hoap3, still, dense_rows, capsys, tmp_path_factory, data, workspace
):
    """Any field of a motion file mutated (types, missing, extra, NaN, huge, deep): `verify` answers exit 3
    with one error line, or a verdict — and a CERTIFIED one holds at 20,001 dense samples, a VIOLATED one
    at the point it names (evaluated by the numeric model, not by intervals)."""
    from safemotion.certify.constraints import Safety
    from test_fuzz_inputs import mutation, run, write

    doc = json.loads(json.dumps(still.to_dict()))
    if data.draw(st.booleans()):  # a bent knee, its splines dropped: a motion whose verdict is not foregone
        doc["parametrisation"]["coefficients"][9][2] += data.draw(st.floats(-1.5, 1.5))
        doc["duration"] = representable_duration(data.draw(st.sampled_from([0.2, 0.6, 1.0])), 6)
        doc.pop("splines")
    mutated, _ = data.draw(mutation(doc))
    path = write(tmp_path_factory.mktemp("fz") / "m.json", mutated)
    code, _ = run(capsys, ["verify", str(path)])
    if code not in (0, 1):
        return
    motion = read_motion(path).for_robot(hoap3)  # a safemotion motion, or its portable splines alone
    safety = Safety.from_dict((motion.task or {}).get("safety"))
    g, names = dense_rows(motion.support, safety)
    state = (
        (lambda t: [motion.trajectory.evaluate(t, d).T for d in range(3)])
        if isinstance(motion, Motion)
        else (lambda t: [motion.evaluate(t, d).T for d in range(3)])
    )
    if code == 0:
        t = np.linspace(0, motion.duration, 20_001)
        values = np.array(g(*state(t)))
        assert values.max() <= 1e-12, names[int(np.argmax(values.max(axis=1)))]
    else:
        cert = sm.certify(
            hoap3,
            motion,
            constraints=required_kinds(motion),
            safety=safety,
            verdict=True,
            workspace=workspace,
        )
        rows = [
            (i, k)
            for i, n in enumerate(cert.constraints)
            if n in names
            for k in range(cert.lower.shape[1])
            if cert.lower[i, k] > 0
        ]
        for i, k in rows[:5]:
            t = np.array([cert.at[i, k]])
            value = float(np.array(g(*state(t)))[names.index(cert.constraints[i]), 0])
            assert value > -1e-9 * cert.scales[i], (cert.constraints[i], value)
