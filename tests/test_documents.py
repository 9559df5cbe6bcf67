"""The document layer (`safemotion.io`, issue 26): every JSON file the package writes carries its
`"format": "safemotion.<kind>/1"` and is valid against its kind's shipped JSON Schema; a reader given a file
of another kind names the file, the kind it expected and the one it got (exit 3 from the CLI).

Cheap here: the shipped library and atlas, the files the package writes without planning. Files that need a
planner or a replay are checked where other tests already make them (`assert_valid` from here): walk and
footsteps in test_navigate, simulation.json in test_fuzz_inputs, motion and rounds.json in test_plan."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from jsonschema import Draft202012Validator
from referencing import Registry, Resource

import safemotion
from safemotion import io
from safemotion.cli import main
from safemotion.errors import InvalidInput

DATA = Path(safemotion.__file__).parent / "data"
EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
SCHEMAS = {name: io.schema(name) for name in (*io.KINDS, "defs")}
_REGISTRY = Registry().with_resources((s["$id"], Resource.from_contents(s)) for s in SCHEMAS.values())
VALIDATORS = {kind: Draft202012Validator(s, registry=_REGISTRY) for kind, s in SCHEMAS.items()}


def assert_valid(doc: dict | str | Path, kind: str) -> dict:
    """`doc` (a document or its file) is a `kind` document, tagged (robot files may be untagged) and valid
    against its schema; returns it."""
    data = io.read_document(doc, kind) if isinstance(doc, (str, Path)) else doc
    assert data.get("format", None if kind != "robot" else io.FORMATS[kind]) == io.FORMATS[kind]
    errors = sorted(VALIDATORS[kind].iter_errors(data), key=lambda e: list(e.absolute_path))
    assert not errors, "\n".join(f"{kind} at {list(e.absolute_path)}: {e.message[:300]}" for e in errors[:5])
    return data


@pytest.fixture(scope="module")
def shipped_atlas() -> dict:
    return io.read_document(DATA / "kick_atlas_hoap3.json", "kick_atlas")


def test_every_kind_has_a_real_schema():
    shipped = {p.name for p in (Path(safemotion.__file__).parent / "schemas").iterdir()}
    assert shipped == {f"{name}.schema.json" for name in SCHEMAS}
    for kind in io.KINDS:
        s = SCHEMAS[kind]
        Draft202012Validator.check_schema(s)
        assert s["properties"]["format"] == {"const": io.FORMATS[kind]} and s["type"] == "object"
        assert ("format" in s.get("required", ())) == (kind != "robot") and len(s["properties"]) >= 3, kind
        assert not VALIDATORS[kind].is_valid({"format": io.FORMATS[kind]}), f"{kind}: an empty one passes"


def test_shipped_library_atlas_and_examples_are_valid(shipped_atlas):
    library = DATA / "step_library_hoap3"
    index = assert_valid(library / "index.json", "library")
    for rel in index["motions"]:  # every file tagged first (byte-level); one swing and one transfer in full
        assert (library / rel).read_bytes().startswith(b'{\n "format": "safemotion.motion/1",'), rel
    for rel in ("motions/swing_L1-R1.json", "motions/transfer_R1.json"):
        assert_valid(library / rel, "motion")
    assert_valid({**shipped_atlas, "entries": shipped_atlas["entries"][:2]}, "kick_atlas")  # the rest: alike
    for scene in EXAMPLES.glob("scene_*.json"):
        assert_valid(scene, "scene")


def test_written_documents_are_valid(hoap3, shipped_atlas, tmp_path, monkeypatch):
    import safemotion.library.atlas as atlas_build
    from safemotion.replan.coverage import CoverageMap
    from safemotion.report.kick import reachable
    from safemotion.robot.load import robot_from_description
    from safemotion.trajectory.motion import rest_motion

    assert_valid(rest_motion(hoap3, "right", 0.6).save(tmp_path / "motion.json"), "motion")
    entry = shipped_atlas["entries"][0]
    monkeypatch.setattr(atlas_build, "atlas_job", lambda job: {"entry": entry, "seconds": 0.0})
    atlas_build.build_atlas_parallel(hoap3, tmp_path / "atlas", [(entry["x_m"], entry["h_m"])], workers=1)
    box = assert_valid(next((tmp_path / "atlas" / "boxes").iterdir()), "kick_box")
    assert assert_valid(tmp_path / "atlas" / "kick_atlas.json", "kick_atlas")["entries"] == [box["entry"]]
    reach = reachable(CoverageMap.from_dict(shipped_atlas["coverage"]))
    assert_valid(io.write_document(tmp_path / "reachable.json", "reachable", reach), "reachable")
    robot = {"format": io.FORMATS["robot"], **_robot_description(hoap3)}
    assert_valid(io.write_document(tmp_path / "robot.json", "robot", robot), "robot")
    assert robot_from_description(io.read_document(tmp_path / "robot.json", "robot")).mu == 0.4


def _robot_description(hoap3) -> dict:
    """A robot description with every field kind: HOAP-3 by name, friction and limits overridden."""
    return {
        "name": "hoap3",
        "mu": 0.4,
        "dq_max": 5.0,
        "tau_max": {j: 3.0 for j in hoap3.leg_joints},
        "fixed_joints": {"head_pan": 0.0},
    }


def test_verify_write_tags_an_untagged_file_before_sealing_it(hoap3, tmp_path):
    """Portable splines (untagged) certified with --write: the file gets its tag, and the seal covers it."""
    from safemotion.certify.binding import status
    from safemotion.trajectory.motion import read_motion, rest_motion

    d = io.read_document(rest_motion(hoap3, "right", 0.6).save(tmp_path / "m.json"), "motion")
    path = tmp_path / "splines.json"
    path.write_text(json.dumps({k: d[k] for k in ("robot", "support", "joints", "duration", "splines")}))
    assert main(["verify", str(path), "--only", "q", "--write"]) == 0
    data = assert_valid(path, "motion")
    assert status(hoap3, data, read_motion(path)).status == "partial"  # not "uncertified": still bound


def test_old_untagged_files_still_read(tmp_path):
    """simulation.json and an atlas build's box files written before their tag: read back as before."""
    (tmp_path / "simulation.json").write_text(json.dumps({"fell": False, "trajectory": None}))
    assert io.read_document(tmp_path / "simulation.json", "simulation")["fell"] is False
    (tmp_path / "box.json").write_text(json.dumps({"job": {}, "entry": {}, "seconds": 1.0}))
    assert io.read_document(tmp_path / "box.json", "kick_box")["seconds"] == 1.0
    with pytest.raises(InvalidInput, match="expected a safemotion.scene/1 file, got no 'format' field"):
        io.read_document(tmp_path / "simulation.json", "scene")


def test_a_file_of_another_kind_is_named(hoap3, tmp_path, capsys):
    from safemotion.library.store import Library
    from safemotion.navigate.scene import load_scene
    from safemotion.navigate.walk import load_walk
    from safemotion.replan.kick import Atlas
    from safemotion.trajectory.motion import Motion

    scene = EXAMPLES / "scene_obstacles.json"
    motion = DATA / "step_library_hoap3" / "motions" / "transfer_R1.json"
    wrong = f"{str(scene)!r}: expected a safemotion.motion/1 file, got safemotion.scene/1"
    with pytest.raises(InvalidInput) as exc:
        Motion.load(scene)
    assert str(exc.value) == wrong
    assert main(["verify", str(scene)]) == 3 and wrong in capsys.readouterr().err
    for read, kind in ((load_scene, "scene"), (load_walk, "walk"), (Atlas.load, "kick_atlas")):
        with pytest.raises(InvalidInput) as exc:
            read(motion)
        assert f"{str(motion)!r}: expected a safemotion.{kind}/1 file, got safemotion.motion/1" in str(
            exc.value
        )
    (tmp_path / "index.json").write_bytes(motion.read_bytes())
    with pytest.raises(InvalidInput, match="expected a safemotion.library/1 file, got safemotion.motion/1"):
        Library.load(tmp_path)
    code = main(["verify", str(motion), "--robot", str(motion)])
    assert (
        code == 3
        and f"{str(motion)!r}: expected a safemotion.robot/1 file, got safemotion.motion/1"
        in capsys.readouterr().err
    )


@pytest.mark.parametrize(
    "raw,words",
    [
        (b"[1, 2]", "must hold a JSON object, got a list"),
        (b"{,}", "cannot read JSON file"),
        (b'{"format": 5}', "expected a safemotion.scene/1 file, got format 5"),
        (b" " * 65 + b"{}", "too large"),
    ],
)
def test_reader_errors_name_the_file(tmp_path, monkeypatch, raw, words):
    monkeypatch.setattr(io, "MAX_BYTES", 64)
    path = tmp_path / "doc.json"
    path.write_bytes(raw)
    with pytest.raises(InvalidInput, match=words) as exc:
        io.read_document(path, "scene")
    assert str(path) in str(exc.value)
    with pytest.raises(InvalidInput, match="No such file"):
        io.read_document(tmp_path / "missing.json", "scene")


def test_write_document_tags_first_and_refuses_another_kind(tmp_path):
    path = io.write_document(tmp_path / "r.json", "rounds", {"method": "grid", "rounds": [], "t": math.inf})
    assert (
        path.read_text()
        == '{\n "format": "safemotion.rounds/1",\n "method": "grid",\n "rounds": [],\n "t": "inf"\n}'
    )
    with pytest.raises(ValueError, match="safemotion.motion/1"):
        io.write_document(tmp_path / "r.json", "rounds", {"format": io.FORMATS["motion"]})
    assert [p.name for p in tmp_path.iterdir()] == ["r.json"]  # no temporary file left
