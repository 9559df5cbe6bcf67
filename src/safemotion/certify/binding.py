"""A certificate bound to exactly the content it proves, and what a reader may conclude from a file.

`bind` stores in the certificate the SHA-256 of a canonical JSON form (sorted keys, no spaces, floats as
Python writes them: exact round trip) of everything the proof depends on:
- the robot model (`robot.identity.model_hash`: URDF text, leg and fixed joints, soles, limits, friction);
- the motion document as written, every field but the solver's record (`UNBOUND_FIELDS`): support, joint
  names, duration, the portable `splines` (knots, coefficients, degree — for a safemotion motion exactly its
  parametrisation's curve: `Motion.from_dict` refuses any other), the parametrisation, the fixed joints, the
  task record (phase, chain target, safety, impact, constraint kinds), cost and margins;
- the certificate itself (constraints, kinds, scales, cover, every bound, its stats) minus the binding.

`status` recomputes the digest from the file as read: any edited digit — a coefficient, a knot, a bound, a
limit of the robot — gives another digest and the file is uncertified, saying why. A digest is not a
signature: it shows the content is the one this package certified, not who wrote the file.

What is *required* is the reader's, not the file's: a certificate counts as full only when its kinds
include the whole set of the motion's phase (`required_kinds`); a file's task may add kinds, never remove.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

from safemotion.certify.constraints import ALL_KINDS, FLOOR_KINDS, KINDS, TRANSFER_KINDS
from safemotion.errors import InvalidInput
from safemotion.io import json_ready, json_text
from safemotion.robot.identity import model_hash
from safemotion.robot.load import Robot
from safemotion.trajectory.motion import Motion

COVERS = (
    "robot model hash, every field of the motion document but the solver record (support, joints, duration, "
    "splines as written, parametrisation, fixed joints, task, cost, margins) and the certificate: SHA-256 of "
    "canonical JSON"
)
UNBOUND_FIELDS = (
    "certificate",
    "certified",
    "solver",
)  # the proof itself, a flag derived from it, the planner's log


def canonical(obj) -> bytes:
    """The canonical JSON bytes of `obj` (as it is written to a file and read back)."""
    return json_text(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=False).encode()


def digest(robot: Robot | str, motion: dict, certificate: dict) -> str:
    """SHA-256 (hex) of the robot model (a `Robot` or its `model_hash`), every field of motion document
    `motion` but `UNBOUND_FIELDS`, and the certificate without its binding."""
    model = robot if isinstance(robot, str) else model_hash(robot)
    content = {
        "model_hash": model,
        "motion": {k: v for k, v in motion.items() if k not in UNBOUND_FIELDS},
        "certificate": {k: v for k, v in certificate.items() if k != "binding"},
    }
    return hashlib.sha256(canonical(content)).hexdigest()


def required_kinds(motion) -> tuple[str, ...]:
    """The constraint kinds a full certificate of `motion` covers: the whole set of its phase (double support:
    both cones and the closed chain; single support: joints, the support cone, F_z, self-collision and the
    swing sole never below the floor — "floor", or its task's stricter "ground"), plus any kind its own task
    adds (a file may add constraints, never remove one)."""
    task = getattr(motion, "task", None) or {}
    if not isinstance(task, dict):
        raise InvalidInput(f"motion file: 'task' must be an object, got {type(task).__name__}")
    double = task.get("phase") == "double"
    base = TRANSFER_KINDS if double else KINDS
    extra = task.get("continuous") or ()
    if not isinstance(extra, (list, tuple)) or not all(isinstance(k, str) for k in extra):
        raise InvalidInput(f"motion file: task.continuous must be a list of constraint kinds, got {extra!r}")
    unknown = sorted(set(extra) - set(ALL_KINDS))
    if unknown:
        raise InvalidInput(
            f"motion file: unknown constraint kinds {unknown} in task.continuous; expected some of "
            f"{list(ALL_KINDS)}"
        )
    thesis_rows = {"zmp", "friction"}  # the thesis's contact rows add nothing once the cone is checked
    kinds = base + tuple(k for k in extra if k not in base and k not in thesis_rows)
    if not double and "ground" not in kinds:  # "ground" (a task's clearance) implies "floor"
        kinds += FLOOR_KINDS
    return kinds


def seal(robot: Robot, data: dict, certificate) -> dict:
    """The JSON form of `certificate` (a `Certificate` of exactly the motion document `data`), bound to it."""
    cert = json_ready(certificate.to_dict())
    cert["binding"] = {"sha256": digest(robot, data, cert), "covers": COVERS, "model_hash": model_hash(robot)}
    return cert


def bind(robot: Robot, motion: Motion, certificate) -> Motion:
    """`motion` carrying `certificate` (a `Certificate` of exactly this motion) bound to its content."""
    return motion.with_(
        certified=certificate.certified, certificate=seal(robot, motion.to_dict(), certificate)
    )


@dataclass(frozen=True)
class Standing:
    """What a reader may say of a file's embedded certificate: `certified` only when it is bound to this
    content and covers the required kinds; `status` one of certified, partial, violated, undecided,
    uncertified; `reason` in words."""

    certified: bool
    status: str
    reason: str


def status(robot: Robot, data: dict, motion=None, model: str | None = None) -> Standing:
    """The standing of the certificate embedded in motion document `data` (as read from its file), recomputed:
    its binding digest against this content and `robot` (`model`: its `model_hash`, if known), its verdict,
    its coverage of `required_kinds`."""
    model = model or model_hash(robot)
    cert = data.get("certificate")
    if not isinstance(cert, dict) or not cert:
        return Standing(False, "uncertified", "the file holds no certificate (run `safemotion verify`)")
    binding = cert.get("binding")
    if not isinstance(binding, dict) or not isinstance(binding.get("sha256"), str):
        return Standing(
            False,
            "uncertified",
            "its certificate is not bound to its content (written by an older "
            "version or another tool): run `safemotion verify` to prove it",
        )
    if binding.get("model_hash") != model:
        return Standing(
            False,
            "uncertified",
            f"its certificate is for robot model {binding.get('model_hash')}, "
            f"not this {robot.name!r} model ({model})",
        )
    if digest(model, data, cert) != binding["sha256"]:
        return Standing(
            False,
            "uncertified",
            "the file was changed after its certificate was computed (its "
            "content no longer has the certified SHA-256)",
        )
    verdict = cert.get("status")
    if verdict != "certified":
        return Standing(False, str(verdict), f"its certificate is {verdict}")
    try:
        kinds = {c["kind"] for c in cert["constraints"]}
    except (KeyError, TypeError):
        return Standing(False, "uncertified", "its certificate lists no constraint kinds")
    if motion is None:
        motion = Motion.from_dict(data) if "parametrisation" in data else None
    missing = [k for k in required_kinds(motion) if k not in kinds]
    if missing:
        return Standing(False, "partial", f"certified for {sorted(kinds)} only, not {missing}")
    return Standing(True, "certified", "bound to this content, every required constraint proven")
