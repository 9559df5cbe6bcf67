"""The step library on disk (`"format": "safemotion.library/1"`): a folder with `index.json` and one motion
file per swing and per transfer (`motions/`), each with its certificate.

index.json: `format`, `robot` (name or description), `model_hash` (of the robot model the motions were
planned for: URDF text, leg joints, soles, limits, friction, fixed joints), `contact`, `safety`, `cost`,
`conventions`, `postures` (per name: L, l, α, the placement (x, y, yaw) of the placed sole in the support
sole frame, both IK configurations by joint name), `rules`, `steps` (per name: from, to, support, swing,
files of its swing and transfer, cost, duration, certified), `motions` (per job: file, status, reason, and
the SHA-256 of the file's bytes), `build` (seconds, workers). Loading with a robot re-checks every step's
files against those hashes and their bound certificates (`certify.binding`): a step whose file was edited,
replaced or is not proven is marked uncertified (`demoted`), never used.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path

from safemotion.certify.constraints import Safety
from safemotion.errors import InvalidInput
from safemotion.io import parse_document, read_document, write_document
from safemotion.robot.identity import model_hash
from safemotion.robot.load import Robot
from safemotion.trajectory.motion import Motion

INDEX = "index.json"


_STEP_NUMBERS = ("cost", "duration_s", "swing_duration_s", "transfer_duration_s")


def _check_index(index: dict, where: str) -> None:
    """The shape of an index: the fields the commands read, each of the expected type (else InvalidInput)."""

    def bad(field_: str, value, expected: str):
        return InvalidInput(f"{where}: {field_} is {value!r:.80}; expected {expected}")

    if not isinstance(index.get("robot"), (str, dict)):
        raise bad("robot", index.get("robot"), "a bundled robot name or a robot description object")
    for key in ("model_hash", "contact", "cost"):
        if not isinstance(index.get(key), str):
            raise bad(key, index.get(key), "a string")
    steps = index.get("steps", {})
    if not isinstance(steps, dict):
        raise bad("steps", steps, "an object {step name: {from, to, support, swing, transfer, certified, …}}")
    for name, e in steps.items():
        if not isinstance(e, dict):
            raise bad(f"steps[{name!r}]", e, "an object {from, to, support, swing, transfer, certified, …}")
        for key in ("from", "to"):
            if not isinstance(e.get(key), str):
                raise bad(f"steps[{name!r}].{key}", e.get(key), "a posture name")
        if e.get("support") not in ("right", "left"):
            raise bad(f"steps[{name!r}].support", e.get("support"), "'right' or 'left'")
        if not isinstance(e.get("certified"), bool):
            raise bad(f"steps[{name!r}].certified", e.get("certified"), "true or false")
        if e["certified"]:
            for key in ("swing", "transfer"):
                if not isinstance(e.get(key), str) or not e[key]:
                    raise bad(f"steps[{name!r}].{key}", e.get(key), "a motion file path inside the library")
            for key in _STEP_NUMBERS:
                v = e.get(key)
                if (
                    isinstance(v, bool)
                    or not isinstance(v, (int, float))
                    or not (math.isfinite(v) and v >= 0)
                ):
                    raise bad(f"steps[{name!r}].{key}", v, "a finite number ≥ 0")


@dataclass
class Library:
    folder: Path
    index: dict
    demoted: list[str] = field(default_factory=list)  # steps the index says certified whose files are not

    @staticmethod
    def load(folder: str | Path, robot: Robot | None = None) -> "Library":
        """Read a library folder; with `robot`, refuse one built for another robot model."""
        folder = Path(folder)
        path = folder / INDEX
        if not path.is_file():
            raise InvalidInput(f"{str(folder)!r} is not a step library: no {INDEX} in it")
        try:
            index = read_document(path, "library")
        except InvalidInput as exc:
            raise InvalidInput(f"{str(folder)!r} is not a step library: {exc}") from exc
        _check_index(index, f"step library {str(folder)!r}: {INDEX}")
        lib = Library(folder, index)
        if robot is not None and index.get("model_hash") != model_hash(robot):
            raise InvalidInput(
                f"library {str(folder)!r} was built for robot model {index.get('model_hash')} "
                f"({index.get('robot')!r}), not for this {robot.name!r} model ({model_hash(robot)}): "
                "rebuild it with `safemotion library build`"
            )
        if robot is not None:
            lib.demoted = lib._check_files(robot)
        return lib

    @staticmethod
    def open(folder: str | Path) -> tuple["Library", Robot]:
        """A library folder and the robot its index describes, its files checked against that robot."""
        from safemotion.robot.load import robot_from_description

        robot = robot_from_description(Library.load(folder).index["robot"])
        return Library.load(folder, robot), robot

    def require(self, safety: Safety, contact: str = "cone") -> None:
        """Refuse a library built under another contact model, or a safety weaker than `safety` in any
        part."""
        if self.index.get("contact") != contact:
            raise InvalidInput(
                f"library {str(self.folder)!r} was built under contact model "
                f"{self.index.get('contact')!r}, not {contact!r}: rebuild it"
            )
        built = Safety.from_dict(self.index.get("safety"))
        if not built.at_least(safety):
            raise InvalidInput(
                f"library {str(self.folder)!r} was built with safety {built.to_dict()}, weaker than "
                f"the {safety.to_dict()} asked for: rebuild it with `--safety`, or ask for less"
            )

    def _check_files(self, robot: Robot) -> list[str]:
        """Mark uncertified every step whose swing or transfer file is not the one the index recorded (SHA-256
        of its bytes) or whose certificate is not bound to its content, certified, of the index's safety.
        Returns one line per step marked."""
        model = model_hash(robot)
        safety = self.index.get("safety")
        files = self.index.get("motions") if isinstance(self.index.get("motions"), dict) else {}
        demoted = []
        for name, entry in self.steps.items():
            if not (isinstance(entry, dict) and entry.get("certified")):
                continue
            for part in ("swing", "transfer"):
                rel = entry.get(part)
                why = self._file_problem(robot, model, rel, (files.get(rel) or {}).get("sha256"), safety)
                if why:
                    entry.update(certified=False, reason=f"{part} file {rel}: {why}")
                    demoted.append(f"step {name}: {entry['reason']}")
                    break
        return demoted

    def _file_problem(self, robot: Robot, model: str, rel, sha256, safety) -> str | None:
        from safemotion.certify.binding import status

        if not isinstance(rel, str):
            return "no file named"
        path = self.folder / rel
        if not path.is_file():
            return "missing"
        raw = path.read_bytes()
        if sha256 != hashlib.sha256(raw).hexdigest():
            return "not the file the index recorded (its SHA-256 differs, or the index records none)"
        try:
            data = parse_document(raw, "motion", repr(str(path)))
            motion = Motion.from_dict(data)
        except InvalidInput as exc:
            return f"unreadable ({exc})"
        standing = status(robot, data, motion, model)
        if not standing.certified:
            return standing.reason
        if (data["certificate"].get("stats") or {}).get("safety") != safety:
            return (
                f"certified with safety {(data['certificate'].get('stats') or {}).get('safety')}, not the "
                f"index's {safety}"
            )
        return None

    @property
    def steps(self) -> dict[str, dict]:
        return self.index.get("steps", {})

    def step(self, name: str) -> dict:
        if name not in self.steps:
            raise InvalidInput(f"unknown step {name!r}; this library has {sorted(self.steps)}")
        return self.steps[name]

    def motion(self, name: str, part: str) -> Motion:
        """The step's "swing" or "transfer" motion."""
        if part not in ("swing", "transfer"):
            raise InvalidInput(f"part must be 'swing' or 'transfer', got {part!r}")
        entry = self.step(name)
        if not entry.get(part):
            raise InvalidInput(
                f"step {name!r} has no {part} motion in this library (failed: "
                f"{entry.get('reason', 'not built')})"
            )
        return Motion.load(self.folder / entry[part])

    def save(self) -> Path:
        return write_document(self.folder / INDEX, "library", self.index)
