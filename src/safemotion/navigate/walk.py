"""The whole-body walk (`safemotion.walk/1`): a footstep plan turned into its sequence of library motions,
each placed in the world.

Each step is its swing then its transfer, both planned and certified in the step's support sole frame;
`support_pose` (x, y, yaw: m, m, rad, world) places that frame. Consecutive motions chain exactly (the
library's rest postures are shared coefficients), so the walk is one continuous joint trajectory. The file
carries every motion's trajectory (without its certificate, to stay small) and, per motion, the certified
library file it came from with that file's SHA-256, so its certificate can be re-checked.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from safemotion.errors import InvalidInput
from safemotion.io import FORMATS, check_kind, parse_document, read_document
from safemotion.navigate.footsteps import Plan, StepSet, footsteps_dict
from safemotion.navigate.scene import Scene
from safemotion.trajectory.motion import Motion


def _sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def walk_dict(steps: StepSet, scene: Scene, plan: Plan) -> dict:
    lib = steps.library
    entries = []
    for move, pose in zip(plan.moves, plan.poses):
        entry = {"step": move.name, "support": move.support, "support_pose": [float(v) for v in pose]}
        for part in ("swing", "transfer"):
            rel = lib.step(move.name)[part]
            motion = lib.motion(move.name, part).to_dict()
            motion.pop("certificate", None)
            motion.pop("solver", None)
            entry[part] = {"library_file": rel, "sha256": _sha256(lib.folder / rel), "motion": motion}
        entries.append(entry)
    return {
        "format": FORMATS["walk"],
        "footsteps": footsteps_dict(steps, scene, plan),
        "library": str(lib.folder),
        "library_model_hash": lib.index.get("model_hash"),
        "steps": entries,
        "obstacles": [[float(v) for v in r] for r in scene.obstacles],
        "margin_m": float(scene.margin_m),
        "world": "x forward, y left (m); support_pose places each motion's support sole frame",
    }


def walk_motions(d: dict) -> tuple[list[Motion], np.ndarray]:
    """The walk's motions in order (swing, transfer, swing, …) and the world pose (x, y, yaw) of the first
    motion's support sole (the replay's origin)."""
    check_kind(d, "walk", "walk")
    motions = []
    try:
        for entry in d["steps"]:
            for part in ("swing", "transfer"):
                motions.append(Motion.from_dict(entry[part]["motion"]))
        origin = np.asarray(d["steps"][0]["support_pose"], float) if d["steps"] else None
    except (KeyError, TypeError, IndexError) as exc:
        raise InvalidInput(f"walk file is missing field {exc}") from exc
    if not motions:
        raise InvalidInput("walk file has no steps: nothing to replay")
    return motions, origin


def walk_placements(d: dict) -> list[np.ndarray]:
    """Per motion of walk `d` (in `walk_motions`' order), where its support sole frame was planned to stand:
    (x m, y m, yaw rad) relative to the first step's support sole (the replay's world). A walk planned in
    the loop (`safemotion.simulate.loop`) stands each step where the robot actually was."""
    from safemotion.navigate.footsteps import compose, invert

    origin = invert(np.asarray(d["steps"][0]["support_pose"], float))
    out = []
    for entry in d["steps"]:
        pose = compose(origin, np.asarray(entry["support_pose"], float))
        out.append(pose)  # the swing stands on the support sole
        out.append(pose)  # and so does the transfer (its motion is planned in the same frame)
    return out


def walk_standing(robot, d: dict) -> list[tuple[str, str, object]]:
    """Per motion of walk `d` (step name, "swing"|"transfer", `certify.binding.Standing`): certified only when
    its library file is the one the walk recorded (SHA-256) and that file's bound certificate holds for the
    motion embedded in the walk (an edited embedded motion, or an edited library file, is uncertified)."""
    from safemotion.certify.binding import Standing, status
    from safemotion.robot.identity import model_hash

    model = model_hash(robot)
    folder = Path(d.get("library") or "")
    out = []
    for entry in d["steps"]:
        for part in ("swing", "transfer"):
            ref = entry[part]
            path = folder / str(ref.get("library_file"))
            if not path.is_file():
                out.append(
                    (entry["step"], part, Standing(False, "uncertified", f"library file {path} not found"))
                )
                continue
            raw = path.read_bytes()
            if hashlib.sha256(raw).hexdigest() != ref.get("sha256"):
                out.append(
                    (
                        entry["step"],
                        part,
                        Standing(
                            False, "uncertified", f"library file {path} changed since the walk was planned"
                        ),
                    )
                )
                continue
            certificate = parse_document(raw, "motion", repr(str(path))).get("certificate")
            out.append(
                (
                    entry["step"],
                    part,
                    status(robot, {**ref["motion"], "certificate": certificate}, model=model),
                )
            )
    return out


def ground_paths(robot, d: dict, rate_hz: float = 200.0) -> dict[str, np.ndarray]:
    """Planned CoM and ZMP of the whole walk on the ground: {"t" (n,) s, "com" (n, 2), "zmp" (n, 2)} m,
    world — each motion evaluated by its own model (single or double support) and placed by its step's
    `support_pose`."""
    from safemotion.model.evaluate import motion_values
    from safemotion.navigate.footsteps import compose
    from safemotion.robot.workspace import Workspace

    workspace = Workspace(robot)  # one evaluator per model of the walk's motions
    out = {"t": [], "com": [], "zmp": []}
    t0 = 0.0
    for entry in d["steps"]:
        pose = np.asarray(entry["support_pose"], float)
        for part in ("swing", "transfer"):
            m = Motion.from_dict(entry[part]["motion"]).for_robot(robot)
            t = np.linspace(0.0, m.duration, max(2, int(m.duration * rate_hz)))
            v = motion_values(robot, m, t, workspace)
            for key in ("com", "zmp"):
                xy = np.c_[v[key][:, :2], np.zeros(len(t))]
                out[key].append(compose(np.broadcast_to(pose, xy.shape), xy)[:, :2])
            out["t"].append(t0 + t)
            t0 += m.duration
    return {k: np.concatenate(v) for k, v in out.items()}


def load_walk(path: str | Path) -> tuple[list[Motion], np.ndarray]:
    return walk_motions(read_document(path, "walk"))
