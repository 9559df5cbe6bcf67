"""A file of the wrong kind given to any command that reads one: the named error ("expected a
safemotion.<kind>/1 file, got …"), exit 3, nothing written."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from safemotion.cli import main

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture(scope="module")
def documents(tmp_path_factory) -> dict[str, Path]:
    """One small file of each kind the commands read (a scene, a footsteps file, an atlas-like document)."""
    folder = tmp_path_factory.mktemp("kinds")
    scene = EXAMPLES / "scene_obstacles.json"
    footsteps = folder / "footsteps.json"
    footsteps.write_text(json.dumps({"format": "safemotion.footsteps/1", "steps": []}))
    index = folder / "library"
    index.mkdir()
    (index / "index.json").write_text(scene.read_text())  # a scene where a library index belongs
    return {"scene": scene, "footsteps": footsteps, "library": index}


CASES = {  # argv (with {scene}, {footsteps}, {library}, {out}), the kind the command expected
    "verify a scene": (["verify", "{scene}"], "safemotion.motion/1", "safemotion.scene/1"),
    "simulate a scene": (["simulate", "{scene}", "-o", "{out}"], "safemotion.motion/1", "safemotion.scene/1"),
    "report a footsteps file": (
        ["report", "{footsteps}", "-o", "{out}"],
        "safemotion.motion/1",
        "safemotion.footsteps/1",
    ),
    "walk a footsteps file": (
        ["walk", "{footsteps}", "-o", "{out}"],
        "safemotion.scene/1",
        "safemotion.footsteps/1",
    ),
    "follow a footsteps file": (
        ["follow", "{footsteps}", "-o", "{out}"],
        "safemotion.scene/1",
        "safemotion.footsteps/1",
    ),
    "kick replan with a scene as atlas": (
        ["kick", "replan", "--x-cm", "1", "--h-cm", "3", "--atlas", "{scene}", "-o", "{out}"],
        "safemotion.kick_atlas/1",
        "safemotion.scene/1",
    ),
    "plan warm-started from a scene": (
        ["plan", "step", "--warm", "{scene}", "-o", "{out}"],
        "safemotion.motion/1",
        "safemotion.scene/1",
    ),
    "verify with a scene as robot": (
        ["verify", "{footsteps}", "--robot", "{scene}"],
        "safemotion.motion/1",
        "safemotion.footsteps/1",
    ),
    "library list of a scene": (
        ["library", "list", "--library", "{library}"],
        "safemotion.library/1",
        "safemotion.scene/1",
    ),
    "walk with a scene as library": (
        ["walk", "{scene}", "--library", "{library}", "-o", "{out}"],
        "safemotion.library/1",
        "safemotion.scene/1",
    ),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_file_of_the_wrong_kind_is_named_exit_3_nothing_written(case, documents, tmp_path, capsys):
    argv, expected, got = CASES[case]
    out = tmp_path / "out"
    code = main([a.format(out=out, **documents) for a in argv])
    err = capsys.readouterr().err.strip()
    assert code == 3, err
    assert len(err.splitlines()) == 1 and err.startswith("error: "), err
    assert f"expected a {expected}" in err and got in err, err
    assert not out.exists()
