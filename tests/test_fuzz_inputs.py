"""No input brings a traceback (issue 25): every command, fed a mutated file of each format, ends with its
verdict or one `error:` line and exit 3, never a traceback or the last-resort "internal error" line, and
never a half-written `-o` folder. In-process (`safemotion.cli.main`): a subprocess costs seconds of imports.

Then one plain test per case the outside probe found (exit 3 or, for a bad flag, argparse's exit 2, with a
message naming the field), and the `-o` staging (`safemotion.output`)."""

from __future__ import annotations

import copy
import json
import os
import shutil
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, assume, given, note, settings
from hypothesis import strategies as st

import safemotion
from safemotion.cli import main
from safemotion.io import read_document
from safemotion.trajectory.motion import rest_motion
from test_documents import assert_valid

DATA = Path(safemotion.__file__).parent / "data"
EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
VERDICTS = {0, 1, 3, 4}  # content errors: a verdict, or exit 3 (4: verify's undecided, soon)

# ------------------------------------------------------------------ valid files of every format


@pytest.fixture(scope="module", autouse=True)
def elsewhere(tmp_path_factory):
    """Run in a scratch folder: MuJoCo writes MUJOCO_LOG.TXT into the working folder on absurd models."""
    here = os.getcwd()
    os.chdir(tmp_path_factory.mktemp("cwd"))
    yield
    os.chdir(here)


@pytest.fixture(scope="module")
def files(tmp_path_factory, hoap3) -> dict:
    """Valid documents (as dicts) of each format, and the folder holding the ones read by path."""
    root = tmp_path_factory.mktemp("valid")
    rest_motion(hoap3, "right", 0.6).save(root / "motion.json")
    motion = read_document(root / "motion.json", "motion")
    portable = {k: motion[k] for k in ("robot", "support", "joints", "splines")}
    robot = {
        "name": "hoap3",
        "mu": 0.5,
        "dq_max": 6.0,
        "tau_max": {j: 3.0 for j in hoap3.leg_joints},
        "soles": {
            f: {"frame": s["frame"], "x": list(s["x"]), "y": list(s["y"])} for f, s in hoap3.soles.items()
        },
        "fixed_joints": {"head_pan": 0.0},
    }
    atlas = read_document(DATA / "kick_atlas_hoap3.json", "kick_atlas")
    atlas = {**atlas, "entries": atlas["entries"][:2], "coverage": None}  # small: read fast
    library = root / "library"
    shutil.copytree(DATA / "step_library_hoap3", library)
    return {
        "root": root,
        "motion": motion,
        "portable": portable,
        "robot": robot,
        "scene": read_document(EXAMPLES / "scene_obstacles.json", "scene"),
        "atlas": atlas,
        "index": read_document(library / "index.json", "library"),
        "library": library,
    }


# ------------------------------------------------------------------ mutations

DEEP = "__deep__"  # replaced, in the written text, by JSON nested 100 000 deep
NOT_FINITE = {"__nan__": "NaN", "__inf__": "Infinity", "__big__": "1" + "0" * 400, "__bigf__": "1e400"}
VALUES = [
    None,
    True,
    "x",
    "0.2",
    "",
    -1,
    0,
    1e308,
    -1e308,
    1e-320,
    2**70,
    [],
    {},
    [1, "a"],
    {"extra": 1},
    [[1, 2], [3]],
    DEEP,
    *NOT_FINITE,
]


def paths(doc, prefix=(), depth=0) -> list[tuple]:
    """Paths to the values of `doc` (the first two items of a list; to depth 5)."""
    out = [prefix]
    if depth >= 5:
        return out
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += paths(v, prefix + (k,), depth + 1)
    elif isinstance(doc, list):
        for i, v in enumerate(doc[:2]):
            out += paths(v, prefix + (i,), depth + 1)
    return out


def mutate(doc, path: tuple, how: str, value):
    """A copy of `doc` with the value at `path` replaced by `value`, deleted, wrapped in a list, or given
    an extra field."""
    doc = copy.deepcopy(doc)
    if not path:
        return value if how == "replace" else doc
    parent = doc
    for k in path[:-1]:
        parent = parent[k]
    key = path[-1]
    if how == "replace":
        parent[key] = value
    elif how == "delete":
        if isinstance(parent, dict):
            del parent[key]
        else:
            parent.pop(key)
    elif how == "wrap":
        parent[key] = [parent[key]]
    elif how == "extra" and isinstance(parent[key], dict):
        parent[key]["unexpected_field"] = value
    return doc


def write(path: Path, doc) -> Path:
    text = json.dumps(doc)
    text = text.replace(json.dumps(DEEP), "[" * 100_000 + "]" * 100_000)
    for token, raw in NOT_FINITE.items():
        text = text.replace(json.dumps(token), raw)
    path.write_text(text)
    return path


def mutation(doc, only=lambda path: True):
    """A strategy of (mutated document, (path, how, value)); the latter noted for a failure's report."""
    candidates = [p for p in paths(doc) if only(p)]

    def made(t):
        note(f"mutation: {t[1]} at {t[0]} with {t[2]!r}")
        return mutate(doc, *t), t

    return st.tuples(
        st.sampled_from(candidates),
        st.sampled_from(["replace", "delete", "wrap", "extra"]),
        st.sampled_from(VALUES),
    ).map(made)


def run(capsys, argv: list[str], out: Path | None = None, allowed=VERDICTS) -> tuple[int, str]:
    """main(argv): exit code and stderr, checked: no traceback, no internal error, exit 3 leaves no output."""
    code = main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert "Traceback" not in err and "internal error" not in err, err
    assert code in allowed, (code, err)
    if code == 3:
        assert err.startswith("error:") or "\nerror:" in err, err
        if out is not None:
            assert not out.exists(), f"exit 3 but {out} was written"
            assert not [p for p in out.parent.iterdir() if ".staging-" in p.name], (
                "staging folder left behind"
            )
    return code, err


SCALE = float(os.environ.get("SAFEMOTION_FUZZ_SCALE", "1"))  # × the examples per test (e.g. 20 to explore)
FUZZ = settings(
    max_examples=int(20 * SCALE),
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


def fresh() -> Path:
    return Path(tempfile.mkdtemp(prefix="fuzz-"))


# ------------------------------------------------------------------ fuzz, one test per format


@FUZZ
@given(data=st.data())
def test_fuzz_robot_description(files, capsys, data):
    """The robot description (a motion file's `robot`), replayed by `simulate` (cheap: no compile)."""
    doc, what = data.draw(mutation(files["robot"]))
    tmp = fresh()
    motion = {**files["motion"], "robot": doc}
    code, err = run(
        capsys,
        ["simulate", write(tmp / "m.json", motion), "-o", tmp / "out", "--hold-s", "0", "--timestep-ms", "1"],
        tmp / "out",
    )
    shutil.rmtree(tmp)


@FUZZ
@given(data=st.data())
def test_fuzz_motion_file_robot_fields(files, capsys, data):
    """A motion file's fields read outside `Motion.from_dict`: robot, fixed_joints, task.safety (verify)."""
    motion = {**files["motion"], "task": {"safety": {"tau": 0.1, "cop_m": 0.005}}}
    doc, (path, how, _) = data.draw(
        mutation(
            motion, only=lambda p: p[:1] in (("robot",), ("fixed_joints",)) or p[:2] == ("task", "safety")
        )
    )
    assume(not (path == ("robot",) and how == "delete"))  # a missing robot: Motion.from_dict's (motion.py)
    tmp = fresh()
    run(capsys, ["verify", write(tmp / "m.json", doc)], allowed=VERDICTS | {2})
    shutil.rmtree(tmp)


@FUZZ
@given(data=st.data())
def test_fuzz_portable_splines(files, capsys, data):
    doc, what = data.draw(mutation(files["portable"]))
    tmp = fresh()
    run(capsys, ["verify", write(tmp / "m.json", doc)], allowed=VERDICTS | {2})
    shutil.rmtree(tmp)


@settings(FUZZ, max_examples=int(8 * SCALE))
@given(data=st.data())
def test_fuzz_scene(files, capsys, data):
    doc, what = data.draw(mutation(files["scene"]))
    tmp = fresh()
    run(capsys, ["walk", write(tmp / "scene.json", doc), "-o", tmp / "out", "--no-report"], tmp / "out")
    shutil.rmtree(tmp)


@settings(FUZZ, max_examples=int(30 * SCALE))
@given(data=st.data())
def test_fuzz_library_index(files, capsys, data):
    doc, what = data.draw(mutation(files["index"], only=lambda p: p[:1] != ("postures",)))
    tmp = fresh()
    library = tmp / "library"
    library.mkdir()
    (library / "motions").symlink_to(files["library"] / "motions")
    write(library / "index.json", doc)
    run(capsys, ["library", "list", "--library", library])
    shutil.rmtree(tmp)


@settings(FUZZ, max_examples=int(12 * SCALE))
@given(data=st.data())
def test_fuzz_kick_atlas(files, capsys, data):
    doc, what = data.draw(mutation(files["atlas"], only=lambda p: "history" not in p))
    e = files["atlas"]["entries"][0]
    tmp = fresh()
    run(
        capsys,
        [
            "kick",
            "replan",
            "--atlas",
            write(tmp / "atlas.json", doc),
            "--x-cm",
            e["x_m"] * 100,
            "--h-cm",
            e["h_m"] * 100,
            "--fast-only",
            "--no-report",
            "-o",
            tmp / "out",
        ],
        tmp / "out",
    )
    shutil.rmtree(tmp)


# ------------------------------------------------------------------ the cases the probe found


def _motion_with(files, **fields):
    d = copy.deepcopy(files["motion"])
    for k, v in fields.items():
        if v is ...:
            d.pop(k)
        else:
            d[k] = v
    return d


ROBOT_CASES = [  # (robot description change, words the message must contain)
    ({"tau_max": "big"}, "tau_max"),
    ({"tau_max": "0.2"}, "tau_max"),
    ({"tau_max": {"r_knee": "3"}}, "tau_max for 'r_knee'"),
    ({"dq_max": -1}, "dq_max"),
    ({"dq_max": float("nan")}, "NaN"),
    ({"mu": "0.5"}, "mu"),
    ({"fixed_joints": {"head_pan": "x"}}, "head_pan"),
    ({"fixed_joints": [1, 2]}, "fixed_joints"),
    ({"soles": {"right": 5, "left": 5}}, "soles['right']"),
    (
        {"soles": {"right": {"frame": "r_sole", "x": [0.1, 0.2], "y": [-0.04, 0.03]}, "left": {}}},
        "sole 'right' x",
    ),
    ({"soles": [1]}, "soles"),
    ({"leg_joints": "abc"}, "leg_joints"),
]


@pytest.mark.parametrize("change,words", ROBOT_CASES)
def test_bad_robot_description_named(files, capsys, tmp_path, change, words):
    motion = _motion_with(files, robot={"name": "hoap3", **change})
    code, err = run(capsys, ["verify", write(tmp_path / "m.json", motion)], allowed={3})
    assert words in err, err


@pytest.mark.parametrize(
    "change,words",
    [
        ({"fixed_joints": {"head_pan": "x"}}, "head_pan"),
        ({"task": {"safety": {"tau": "x"}}}, "safety tau"),
        ({"task": {"safety": {"tau": "0.1"}}}, "safety tau"),
        ({"task": {"safety": [1]}}, "safety must be an object"),
    ],
)
def test_bad_motion_file_fields_named(files, capsys, tmp_path, change, words):
    code, err = run(
        capsys, ["verify", write(tmp_path / "m.json", _motion_with(files, **change))], allowed={3}
    )
    assert words in err, err


@pytest.mark.parametrize(
    "change,words",
    [
        ({"duration": "1.0"}, "duration"),
        ({"support": ...}, "support"),
        ({"robot": ...}, "robot"),
        ({"task": [1, 2]}, "task"),
        ({"parametrisation": {"coefficients": [[0.0] * 5] * 11 + [[0.0] * 4]}}, "equal-length rows"),
        ({"parametrisation": {"coefficients": [["0.1"] * 5] * 12}}, "numbers"),
    ],
)
def test_bad_motion_fields_owned_by_motion_from_dict(files, capsys, tmp_path, change, words):
    code, err = run(
        capsys, ["verify", write(tmp_path / "m.json", _motion_with(files, **change))], allowed={3}
    )
    assert words in err, err


@pytest.mark.parametrize(
    "text,words",
    [
        (b"[" * 100_000 + b"]" * 100_000, "nested too deeply"),
        (b'{"duration": 1' + b"0" * 400 + b"}", "401 digits"),
        (b'{"duration": 1e400}', "float range"),
        (b'{"duration": NaN}', "NaN"),
        (b'{"duration": -Infinity}', "Infinity"),
        (b"[1, 2]", "JSON object"),
        (b'\xff\xfe{"a": 1}', "cannot read JSON"),
        (b'{"a": ', "cannot read JSON"),
    ],
)
def test_unreadable_json_named(capsys, tmp_path, text, words):
    (tmp_path / "m.json").write_bytes(text)
    code, err = run(capsys, ["verify", tmp_path / "m.json"], allowed={3})
    assert words in err, err


def _spline(files, **change):
    d = copy.deepcopy(files["portable"])
    d["splines"][0].update(change)
    return d


@pytest.mark.parametrize(
    "make,words",
    [
        (
            lambda f: _spline(f, knots=[0.0] * 4 + [i / 20_000 for i in range(1, 20_000)] + [1.0] * 4),
            "at most 1000",
        ),
        (lambda f: _spline(f, coefficients=["0.2"] * 9), "coefficients[0] must be a finite number"),
        (lambda f: _spline(f, knots="abc"), "knots must be a list"),
        (lambda f: _spline(f, degree=40), "degree"),
        (lambda f: {**f["portable"], "duration": "0.6"}, "duration"),
        (lambda f: {**f["portable"], "joints": "abc"}, "joints"),
    ],
)
def test_bad_portable_splines_named(files, capsys, tmp_path, make, words):
    code, err = run(capsys, ["verify", write(tmp_path / "m.json", make(files))], allowed={3})
    assert words in err, err


@pytest.mark.parametrize(
    "change,words",
    [
        ({"obstacles": 5}, "'obstacles' must be a list"),
        ({"obstacles": None}, "'obstacles' must be a list"),
        ({"obstacles": [{"x": 0.0, "y": 9.0, "length": 0.01, "width": 0.01}] * 100_000}, "at most 1000"),
        ({"obstacles": [{"x": "0.2", "y": 0.0, "length": 0.1, "width": 0.1}]}, "obstacles[0].x"),
        ({"robot": 5}, "'robot'"),
        ({"goal": None, "target": {"path": [["0", 1, 2]]}}, "target.path"),
        ({"goal": None, "target": 5}, "'target' must be an object"),
    ],
)
def test_bad_scene_named(files, capsys, tmp_path, change, words):
    scene = {**files["scene"], **change}
    if scene.get("goal") is None:
        scene.pop("goal", None)
    out = tmp_path / "out"
    code, err = run(
        capsys, ["walk", write(tmp_path / "s.json", scene), "-o", out, "--no-report"], out, allowed={3}
    )
    assert words in err, err


@pytest.mark.parametrize(
    "change,words",
    [
        (lambda a: a.pop("entries"), "entries is None"),
        (lambda a: a["entries"][0]["box"].update(indices=[0, 1, 10_000]), "indices"),
        (lambda a: a["entries"][0]["box"].update(indices=[-1]), "indices"),
        (lambda a: a["entries"][0].update(x_m="0.01"), "entries[0].x_m"),
        (lambda a: a.update(duration_s="1.5"), "duration_s"),
        (
            lambda a: a.update(coverage={"x_m": [0, 1], "h_m": [0, 1], "box": [[5]], "bound_m": [[0.0]]}),
            "coverage.box",
        ),
        (lambda a: a.update(coverage={"x_m": 3}), "coverage.x_m"),
    ],
)
def test_bad_atlas_named(files, capsys, tmp_path, change, words):
    atlas = copy.deepcopy(files["atlas"])
    change(atlas)
    out = tmp_path / "out"
    code, err = run(
        capsys,
        [
            "kick",
            "replan",
            "--atlas",
            write(tmp_path / "a.json", atlas),
            "--x-cm",
            "1",
            "--h-cm",
            "3",
            "--fast-only",
            "-o",
            out,
        ],
        out,
        allowed={3},
    )
    assert words in err, err


@pytest.mark.parametrize(
    "change,words",
    [
        (lambda i: i.update(steps=[1, 2]), "steps is [1, 2]"),
        (lambda i: next(iter(i["steps"].values())).pop("from"), ".from is None"),
        (lambda i: next(iter(i["steps"].values())).update(duration_s="1"), ".duration_s"),
        (lambda i: i.update(robot=5), "robot is 5"),
    ],
)
def test_bad_library_index_named(files, capsys, tmp_path, change, words):
    index = copy.deepcopy(files["index"])
    change(index)
    (tmp_path / "lib").mkdir()
    write(tmp_path / "lib" / "index.json", index)
    code, err = run(capsys, ["library", "list", "--library", tmp_path / "lib"], allowed={3})
    assert words in err, err


BAD_FLAGS = [  # a bad flag: argparse's usage error (exit 2), naming the flag and the range
    (["plan", "step", "--coefficients", "200"], "--coefficients"),
    (["kick", "plan", "--coefficients", "3"], "--coefficients"),
    (["verify", "m.json", "--intervals", "0"], "--intervals"),
    (["verify", "m.json", "--intervals", "100000"], "--intervals"),
    (["walk", "s.json", "--method", "tree", "--depth", "100"], "--depth"),
    (["walk", "s.json", "--deadline-s", "nan"], "--deadline-s"),
    (["simulate", "m.json", "--timestep-ms", "1e-7"], "--timestep-ms"),
    (["simulate", "m.json", "--hold-s", "1e308"], "--hold-s"),
    (["simulate", "m.json", "--mu-scale", "-1"], "--mu-scale"),
    (["simulate", "m.json", "--mu-scale", "nan"], "--mu-scale"),
    (["simulate", "m.json", "--kp", "inf"], "--kp"),
    (["kick", "replan", "--x-cm", "1e308", "--h-cm", "3"], "--x-cm"),
    (["kick", "replan", "--x-cm", "1", "--h-cm", "nan"], "--h-cm"),
    (["kick", "box", "--h-cm", "0"], "--h-cm"),
]


@pytest.mark.parametrize("argv,flag", BAD_FLAGS)
def test_bad_flags_refused_at_parse_time(capsys, argv, flag):
    with pytest.raises(SystemExit) as exc:
        main(argv + ["-o", "never-written"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert flag in err and "expected" in err, err
    assert not Path("never-written").exists()


# ------------------------------------------------------------------ -o, resource limits, the last resort

COMMANDS_WITH_OUTPUT = [
    lambda f, o: ["plan", "step", "-o", o],
    lambda f, o: ["kick", "plan", "-o", o],
    lambda f, o: ["kick", "box", "-o", o],
    lambda f, o: ["kick", "replan", "--x-cm", "1", "--h-cm", "3", "-o", o],
    lambda f, o: ["simulate", f["root"] / "motion.json", "-o", o],
    lambda f, o: ["report", f["root"] / "motion.json", "-o", o],
    lambda f, o: ["walk", EXAMPLES / "scene_obstacles.json", "-o", o],
    lambda f, o: ["follow", EXAMPLES / "scene_follow.json", "-o", o],
    lambda f, o: ["library", "show", "R1-L1", "-o", o],
    lambda f, o: ["library", "build", "-o", o],
    lambda f, o: ["demo", "-o", o],
]


@pytest.mark.parametrize("command", COMMANDS_WITH_OUTPUT)
@pytest.mark.parametrize("where", ["file", "under a file", "uncreatable"])
def test_bad_output_refused_before_any_work(files, capsys, tmp_path, command, where):
    (tmp_path / "a_file").write_text("keep")
    out = {
        "file": tmp_path / "a_file",
        "under a file": tmp_path / "a_file" / "sub",
        "uncreatable": Path("/proc/no/such/folder"),
    }[where]
    code, err = run(capsys, command(files, out), allowed={3})
    assert str(out if where != "under a file" else out) in err or "a_file" in err, err
    assert (tmp_path / "a_file").read_text() == "keep"


def test_output_is_all_or_nothing(files, capsys, tmp_path, monkeypatch):
    """A failure after some files are written (here: the plot) leaves the -o folder as it was."""
    import safemotion.report.simulation as sim_report

    def broken(*a, **k):
        raise OSError(28, "No space left on device", str(k.get("path", "simulation.png")))

    monkeypatch.setattr(sim_report, "plot_simulation", broken)
    out = tmp_path / "out"
    argv = ["simulate", files["root"] / "motion.json", "-o", out, "--hold-s", "0", "--timestep-ms", "1"]
    code, err = run(capsys, argv, out, allowed={3})
    assert "No space left on device" in err and "nothing written" in err
    out.mkdir()
    (out / "simulation.json").write_text("old")
    code, err = run(capsys, argv, allowed={3})
    assert (out / "simulation.json").read_text() == "old" and sorted(p.name for p in out.iterdir()) == [
        "simulation.json"
    ]
    assert not [p for p in tmp_path.iterdir() if ".staging-" in p.name]
    monkeypatch.undo()
    code, err = run(capsys, argv, allowed={0, 1})
    assert sorted(p.name for p in out.iterdir()) == ["simulation.json", "simulation.png"]
    assert assert_valid(out / "simulation.json", "simulation")["motion"] == str(files["root"] / "motion.json")


def test_keyboard_interrupt_leaves_nothing(files, capsys, tmp_path, monkeypatch):
    import safemotion.report.simulation as sim_report

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(sim_report, "plot_simulation", interrupted)
    out = tmp_path / "out"
    code = main(
        [
            "simulate",
            str(files["root"] / "motion.json"),
            "-o",
            str(out),
            "--hold-s",
            "0",
            "--timestep-ms",
            "1",
        ]
    )
    err = capsys.readouterr().err
    assert code == 130 and err.strip().startswith("error: interrupted") and len(err.strip().splitlines()) == 1
    assert not out.exists() and not [p for p in tmp_path.iterdir() if ".staging-" in p.name]


def test_internal_error_is_one_line_exit_70(capsys, monkeypatch, files):
    import safemotion.cli as cli
    import safemotion.cli.model

    def bug(args):
        raise ZeroDivisionError("division by zero\nsecond line")

    monkeypatch.setattr(safemotion.cli.model, "run", bug)
    code = cli.main(["model"])
    err = capsys.readouterr().err
    assert code == 70 and err == (
        "error: internal error (a bug — please report it): ZeroDivisionError: division by zero second line\n"
    )
    monkeypatch.setenv("SAFEMOTION_DEBUG", "1")
    assert cli.main(["model"]) == 70 and "Traceback" in capsys.readouterr().err


def test_replay_steps_and_tree_depth_limits(files, capsys, hoap3):
    from safemotion.errors import InvalidInput
    from safemotion.simulate.mjcf import PhysicsOptions
    from safemotion.simulate.replay import MAX_STEPS, Replay
    from safemotion.trajectory.motion import Motion

    motion = Motion.load(files["root"] / "motion.json")
    with pytest.raises(InvalidInput, match=f"at most {MAX_STEPS}"):
        Replay(hoap3, PhysicsOptions(timestep_s=1e-5)).run(motion, hold_s=59.0)
    with pytest.raises(InvalidInput, match="timestep_s"):
        PhysicsOptions(timestep_s=1e-10)
    from safemotion.navigate.footsteps import MAX_TREE_DEPTH, tree_search

    with pytest.raises(InvalidInput, match="depth"):
        tree_search(None, None, depth=MAX_TREE_DEPTH + 1)
    from safemotion.trajectory.bspline import SplineBasis

    with pytest.raises(InvalidInput, match="Ns"):
        SplineBasis(200)


URDF_CASES = [  # (change of the HOAP-3 URDF text, words of the InvalidModel)
    (
        lambda t: __import__("re").sub(r"<inertial>.*?</inertial>", "", t, flags=__import__("re").S),
        "total mass 0",
    ),
    (lambda t: t.replace('<mass value="', '<mass value="-', 1), "mass is '-"),
    (lambda t: __import__("re").sub(r'ixx="[^"]*"', 'ixx="nan"', t, count=1), "ixx is 'nan'"),
    (
        lambda t: __import__("re").sub(r'<mass value="[^"]*"', '<mass value="abc"', t, count=1),
        "mass is 'abc'",
    ),
]


@pytest.mark.parametrize("change,words", URDF_CASES)
def test_urdf_physical_sanity(tmp_path, change, words):
    from safemotion.errors import InvalidModel
    from safemotion.robot.load import load_robot
    from safemotion.robot.registry import bundled

    spec = bundled("hoap3")
    (tmp_path / "r.urdf").write_text(change(spec.urdf.read_text()))
    with pytest.raises(InvalidModel, match=__import__("re").escape(words)):
        load_robot(tmp_path / "r.urdf", leg_joints=spec.leg_joints, soles=spec.soles)


def test_staged_output_all_or_nothing_nested_and_final(tmp_path):
    from safemotion.errors import InvalidInput
    from safemotion.output import final, staged

    target = tmp_path / "new" / "deeper"
    with pytest.raises(RuntimeError):
        with staged(target) as out:
            (out / "a.txt").write_text("a")
            raise RuntimeError("fails after a write")
    assert not (tmp_path / "new").exists()  # nor the parent it made
    with staged(target) as out:
        with staged(out) as inner:  # a command calling another: the same staging folder
            assert inner == out
            (inner / "sub").mkdir()
            (inner / "sub" / "b.txt").write_text("b")
        assert final(out / "sub" / "b.txt") == target.resolve() / "sub" / "b.txt" and not target.exists()
    assert (target / "sub" / "b.txt").read_text() == "b" and final(target / "x") == target / "x"
    with staged(target) as out:  # into an existing folder: files replaced, others kept
        (out / "c.txt").write_text("c")
    assert sorted(p.name for p in target.iterdir()) == ["c.txt", "sub"]
    (tmp_path / "file").write_text("")
    for bad in (tmp_path / "file", tmp_path / "file" / "x"):
        with pytest.raises(InvalidInput, match="file"):
            with staged(bad):
                pass


def test_an_atlas_with_an_infinite_coverage_cell_is_refused_by_name():
    import json

    from safemotion.errors import InvalidInput
    from safemotion.replan.kick import Atlas, default_atlas_path

    d = json.loads(default_atlas_path().read_text())
    d["coverage"]["box"][0][0] = float("inf")
    with pytest.raises(InvalidInput, match=r"coverage is malformed \(OverflowError"):
        Atlas.from_dict(d)
